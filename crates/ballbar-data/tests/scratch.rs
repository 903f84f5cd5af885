#[test]
fn scratch() {
    let t = ballbar_data::b5r::from_path("/work/shared/data/renishaw/XY 360deg 100mm 20091029-150241.b5r").unwrap();
    let ccw = t.data_arc(ballbar_data::Direction::Ccw).unwrap();
    let cw = t.data_arc(ballbar_data::Direction::Cw).unwrap();
    println!("{} {} {:.4} {:?}", ccw.len(), cw.len(), ccw[0].angle_deg, t.date_started);
    let s = ballbar_data::b5r::to_string(&t).unwrap();
    std::fs::write("/tmp/rt.b5r", &s).unwrap();
    assert_eq!(ballbar_data::b5r::from_str(&s).unwrap(), t);
    let c = ballbar_data::csv::to_string(&t).unwrap();
    std::fs::write("/tmp/rt.csv", &c).unwrap();
    let t2 = ballbar_data::csv::from_str(&c).unwrap();
    let c2 = ballbar_data::csv::to_string(&t2).unwrap();
    assert_eq!(c, c2);
    let j = ballbar_data::json::to_string(&t).unwrap();
    assert_eq!(ballbar_data::json::from_str(&j).unwrap(), t);
}
