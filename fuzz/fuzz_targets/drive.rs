//! Fuzz the drive file of `ballbar tune`: arbitrary bytes go through the
//! same read and check as the command (`TuneOptions::from_json`). No input
//! panics; what reads is valid and writes back to the same options; and for
//! a drive whose one setting is cheap to simulate, the current controller is
//! evaluated (the bounded simulations of `tune`) without error, giving
//! either an unstable verdict without numbers or finite numbers.
#![no_main]

use ballbar_diagnose::tune::evaluate;
use ballbar_diagnose::{Status, TuneOptions};
use libfuzzer_sys::fuzz_target;

/// The sub-steps of one setting's three simulations beyond which the target
/// only reads and checks: the default drive takes 5.5·10⁴ (a few ms), the
/// largest the options allow 10⁸, too slow for fuzzing though bounded.
const FUZZ_SUB_STEPS: f64 = 2e5;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(opts) = TuneOptions::from_json(text) else { return };
    opts.validate().expect("what reads is valid");
    let back = serde_json::to_string(&opts).expect("options serialise");
    assert_eq!(TuneOptions::from_json(&back).expect("written options read back"), opts);
    let steps = opts.sub_steps_per_setting().expect("valid options have a length");
    assert!(steps.is_finite() && steps > 0.0, "{steps}");
    if steps > FUZZ_SUB_STEPS {
        return;
    }
    let s = evaluate(&opts, opts.current_controller()).expect("a valid drive evaluates");
    let json = serde_json::to_value(&s).expect("a setting serialises");
    match s.status() {
        Status::Unstable => {
            assert!(s.instability.is_some() && !s.stable && !s.acceptable);
            for m in ["reversal_lag_ms", "spike_um", "overshoot_percent", "crossings"] {
                assert!(json[m].is_null(), "{m} of an unstable setting: {}", json[m]);
            }
        }
        _ => {
            assert!(s.instability.is_none());
            for (m, v) in [
                ("reversal_lag_ms", s.reversal_lag_ms),
                ("spike_um", s.spike_um),
                ("overshoot_percent", s.overshoot_percent),
            ] {
                assert!(v.is_finite(), "{m} = {v} for {s:?}");
            }
        }
    }
});
