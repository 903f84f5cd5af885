//! Fuzz the JSON reader: no input panics, and what reads round-trips.
#![no_main]

use ballbar_data::json;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = json::from_slice(data) {
        let text = json::to_string(&t).expect("a test that was read can be written");
        assert_eq!(json::from_str(&text).expect("written text reads back"), t);
    }
});
