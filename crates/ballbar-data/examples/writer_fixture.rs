//! Writes the writer fixtures: an ideal XY circle plus a known sinusoid.
//!
//! `cargo run -p ballbar-data --example writer_fixture -- fixtures`
//!
//! Geometry: R = 100 mm, F = 1000 mm/min, data arc 360° from 0°, 45°
//! overshoot each side, 1500 samples in each data arc, CCW then CW. The
//! reading is `2 µm + 5 µm · sin 3θ`, rounded to 0.01 µm like the
//! instrument's output.

use std::path::PathBuf;

use ballbar_data::{Ballbar, Direction, Plane, Run, Software, Test, TestPlane, b5r, csv};

const N_ARC: usize = 1500;
const OFFSET_UM: f64 = 2.0;
const AMPLITUDE_UM: f64 = 5.0;

fn reading_mm(theta_deg: f64) -> f64 {
    let um = OFFSET_UM + AMPLITUDE_UM * (3.0 * theta_deg.to_radians()).sin();
    (um * 100.0).round() / 100_000.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "fixtures".into()));
    let mut t = Test::new(100.0, 1000.0, Plane::new(TestPlane::Xy));
    t.name = "XY 360deg 100mm ideal + 5um sin3".into();
    t.machine = "writer fixture".into();
    t.operator = "ballbar-data example".into();
    t.overshoot_angle_deg = 45.0;
    t.run_order = vec![Direction::Ccw, Direction::Cw];
    // 1500 samples over the arc at the programmed feed, as Renishaw does.
    let arc_time_s = 2.0 * std::f64::consts::PI * 100.0 / (1000.0 / 60.0);
    t.nominal_sample_rate_hz = Some(N_ARC as f64 / arc_time_s);
    t.ballbar = Ballbar { model: "synthetic".into(), ..Ballbar::default() };
    t.software = Software {
        author: "ballbar".into(),
        title: "ballbar-data writer_fixture".into(),
        version: env!("CARGO_PKG_VERSION").into(),
    };
    let lead = (N_ARC as f64 * 45.0 / 360.0).round() as usize;
    for d in Direction::ALL {
        let total = lead + N_ARC + lead;
        let probe = Run::new(d, vec![0.0; total], lead, lead + N_ARC - 1)?;
        let readings: Vec<f64> =
            (0..total).map(|i| reading_mm(probe.angle_of_deg(i, t.arc()))).collect();
        let run = Run::new(d, readings, lead, lead + N_ARC - 1)?
            .with_temperature_c(Some(20.0))
            .with_sample_rate_hz(t.nominal_sample_rate_hz);
        t.runs.push(run);
    }
    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join("ideal-sin3.b5r"), b5r::to_string(&t)?)?;
    std::fs::write(dir.join("ideal-sin3.csv"), csv::to_string(&t)?)?;
    eprintln!("wrote {}/ideal-sin3.b5r and .csv", dir.display());
    Ok(())
}
