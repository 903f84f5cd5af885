//! Analysis speed: the whole analysis (ISO evaluation and the full fit with
//! its searches) of one test, for the real file's size and over 1k to 1M
//! samples per run. Inputs are simulated (ideal axes with a mix of errors).

use std::hint::black_box;

use ballbar::data::Test;
use ballbar::fit::{AnalysisConfig, AnalysisPlan, analyse};
use ballbar::sim::{AxisErrors, CircularTest, CyclicError, Machine, MachineErrors, simulate};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

fn test_with(samples_per_run: usize) -> Test {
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
    cfg.sample_rate_hz = cfg.renishaw_rate_hz() * samples_per_run as f64 / 1500.0;
    simulate(&Machine { errors, ..Machine::ideal() }, &cfg).unwrap()
}

fn bench(c: &mut Criterion) {
    let config = AnalysisConfig::default();
    let mut g = c.benchmark_group("analyse");
    for n in [1_000usize, 1_507, 10_000, 100_000, 1_000_000] {
        let t = test_with(n);
        g.throughput(Throughput::Elements(2 * n as u64));
        if n >= 100_000 {
            g.sample_size(10);
        }
        g.bench_with_input(BenchmarkId::new("samples per run", n), &t, |b, t| {
            b.iter(|| analyse(black_box(t), &config).unwrap())
        });
    }
    g.finish();
    // A batch of same-geometry tests: the plan (recipe and the factored
    // geometry-only columns) is made once.
    let t = test_with(1_507);
    let plan = AnalysisPlan::new(&t, &config).unwrap();
    c.bench_function("analyse with a plan/1507", |b| {
        b.iter(|| plan.analyse(black_box(&t)).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
