//! Fuzz the tolerance reader: no input panics, what reads is valid and
//! writes back to the same tolerances.
#![no_main]

use ballbar_diagnose::Tolerances;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(t) = Tolerances::from_json(text) {
        t.validate().expect("what reads is valid");
        let back = serde_json::to_string(&t).expect("tolerances serialise");
        assert_eq!(Tolerances::from_json(&back).expect("written text reads back"), t);
    }
});
