//! Fuzz the `.b5r` reader: no input panics, and a file that reads writes
//! back to text that reads to the same test.
#![no_main]

use ballbar_data::b5r;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = b5r::from_slice(data) {
        let text = b5r::to_string(&t).expect("a test that was read can be written");
        assert_eq!(b5r::from_str(&text).expect("written text reads back"), t);
    }
});
