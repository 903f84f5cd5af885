//! Simulator speed: one full CCW + CW 360° test (R = 100 mm,
//! F = 1000 mm/min, 45° overshoot, 250 Hz bar sampling) on the paper's
//! servo axes, at 1 ms and 0.1 ms integration steps; and the movement cycle.

use std::hint::black_box;

use ballbar::sim::{CircularTest, Machine, MovementCycle, ServoAxis, movement_cycle, simulate};
use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let machine = Machine::servo(ServoAxis::paper());
    let mut g = c.benchmark_group("circular test (2 runs, 360°, 250 Hz)");
    for step_s in [1e-3, 1e-4] {
        let cfg = CircularTest { sample_rate_hz: 250.0, step_s, ..CircularTest::default() };
        g.bench_function(format!("step {} ms", step_s * 1e3), |b| {
            b.iter(|| simulate(black_box(&machine), black_box(&cfg)).unwrap())
        });
    }
    g.finish();
    let axis = ServoAxis::paper();
    c.bench_function("movement cycle (0.1 ms steps)", |b| {
        b.iter(|| movement_cycle(black_box(&axis), &MovementCycle::default()).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
