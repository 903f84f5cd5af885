//! Fuzz the CSV reader: no input panics, and what reads writes back to a
//! fixed point (written again, the same text).
#![no_main]

use ballbar_data::csv;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let opts = csv::CsvOptions { test_radius_mm: Some(100.0), programmed_feed_mm_per_min: Some(1000.0) };
    if let Ok(t) = csv::from_slice_with(data, &opts) {
        let text = csv::to_string(&t).expect("a test that was read can be written");
        let back = csv::from_str(&text).expect("written text reads back");
        assert_eq!(csv::to_string(&back).expect("writes again"), text);
    }
});
