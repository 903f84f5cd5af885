//! Fuzz the CSV metadata: arbitrary `# key = value` lines (keys of any
//! depth and length, values of any JSON) before a small valid body. No
//! input panics or overflows; what reads validates, and writes back to
//! text that reads to the same test.
#![no_main]

use ballbar_data::csv;
use libfuzzer_sys::fuzz_target;

const BODY: &str = "direction,angle_deg,deviation_um\nCCW,0.5,1.25\nCCW,1.5,1.5\nCCW,2.5,1.0\n";

fuzz_target!(|data: &[u8]| {
    let Ok(meta) = std::str::from_utf8(data) else { return };
    // Each line of the input becomes a metadata line.
    let mut text = String::from("# test_radius_mm = 100\n# programmed_feed_mm_per_min = 1000\n");
    for line in meta.lines() {
        text.push_str("# ");
        text.push_str(line);
        text.push('\n');
    }
    text.push_str(BODY);
    if let Ok(t) = csv::from_str(&text) {
        t.validate().expect("a test that was read is valid");
        let written = csv::to_string(&t).expect("a test that was read can be written");
        let back = csv::from_str(&written).expect("written text reads back");
        assert_eq!(csv::to_string(&back).expect("writes again"), written);
    }
});
