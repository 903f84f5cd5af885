//! Peak memory of one analysis: simulates a test with N samples per run (the
//! bench's machine: squareness, backlash and cyclic error of A, 0.2 µm
//! noise), analyses it, and prints the peak resident set before and after
//! (Linux `VmHWM`). With `--write OUT.b5r` it writes the test instead, for
//! measuring the whole command (`/usr/bin/time -v ballbar analyse OUT.b5r`).
//!
//! `cargo run --release -p ballbar-fit --example memory -- 1000000`

use ballbar_fit::{AnalysisConfig, analyse};
use ballbar_sim::{AxisErrors, CircularTest, CyclicError, Machine, MachineErrors, simulate};

fn peak_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(n) = args.first().and_then(|a| a.parse::<usize>().ok()) else {
        eprintln!("usage: memory SAMPLES_PER_RUN [--write OUT.b5r]");
        std::process::exit(2);
    };
    let errors = MachineErrors {
        squareness_um_per_m: 20.0,
        a: AxisErrors {
            cyclic: vec![CyclicError { pitch_mm: 5.0, amplitude_um: 1.0, phase_deg: 0.0 }],
            ..AxisErrors::default().with_backlash_um(3.0)
        },
        noise_um: 0.2,
        ..Default::default()
    };
    let mut cfg =
        CircularTest { overshoot_angle_deg: 2.0, step_s: 1e-3, ..CircularTest::default() };
    cfg.sample_rate_hz = cfg.renishaw_rate_hz() * n as f64 / 1500.0;
    let test = simulate(&Machine { errors, ..Machine::ideal() }, &cfg).expect("simulates");
    if let (Some("--write"), Some(out)) = (args.get(1).map(String::as_str), args.get(2)) {
        let text = ballbar_data::b5r::to_string(&test).expect("writes");
        std::fs::write(out, text).expect("writes the file");
        return;
    }
    let samples: usize = test.runs.iter().map(|r| r.arc_len()).sum();
    let before = peak_kib().unwrap_or(0);
    let a = analyse(&test, &AnalysisConfig::default()).expect("analyses");
    let after = peak_kib().unwrap_or(0);
    println!(
        "{n} samples per run ({samples} in all): peak {:.1} MB with the test, {:.1} MB after the analysis, {:.0} bytes per sample (residual RMS {:.3} µm)",
        before as f64 / 1024.0,
        after as f64 / 1024.0,
        (after.saturating_sub(before) * 1024) as f64 / samples as f64,
        a.fit.residual_rms_um
    );
}
