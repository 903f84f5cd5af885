//! Reading throughput of the `.b5r`, CSV and JSON readers.
//!
//! Input: the real Renishaw file when `BALLBAR_SHARED_DATA` is set, else a
//! generated file of the same size (two runs of 1883 and 1882 readings).
//! Reported as MB/s (bytes) and samples/s (readings).

use std::hint::black_box;

use ballbar::data::{Direction, Format, Plane, Run, Test, TestPlane, b5r, csv, json};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn input() -> (String, Vec<u8>) {
    if let Some(bytes) = ballbar_testdata::RealFile::Xy360.bytes() {
        return ("real file".into(), bytes);
    }
    let mut t = Test::new(100.0, 1000.0, Plane::new(TestPlane::Xy));
    t.start_angle_deg = 45.0;
    t.end_angle_deg = 45.0;
    for (d, n) in [(Direction::Ccw, 1883), (Direction::Cw, 1882)] {
        let r: Vec<f64> = (0..n).map(|i| ((i as f64 * 0.01).sin() * 500.0).round() / 1e5).collect();
        t.runs.push(Run::new(d, r, 188, n - 189).unwrap());
    }
    ("generated, real-file size".into(), b5r::to_string(&t).unwrap().into_bytes())
}

fn bench(c: &mut Criterion) {
    let (what, bytes) = input();
    let test = b5r::from_slice(&bytes).unwrap();
    let samples: usize = test.runs.iter().map(|r| r.readings_mm().len()).sum();
    let csv_text = csv::to_string(&test).unwrap();
    let json_text = json::to_string(&test).unwrap();

    let mut g = c.benchmark_group(format!("read bytes ({what})"));
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("b5r", |b| b.iter(|| b5r::from_slice(black_box(&bytes)).unwrap()));
    g.throughput(Throughput::Bytes(csv_text.len() as u64));
    g.bench_function("csv", |b| b.iter(|| csv::from_str(black_box(&csv_text)).unwrap()));
    g.throughput(Throughput::Bytes(json_text.len() as u64));
    g.bench_function("json", |b| b.iter(|| json::from_str(black_box(&json_text)).unwrap()));
    g.finish();

    let mut g = c.benchmark_group(format!("read samples ({what})"));
    g.throughput(Throughput::Elements(samples as u64));
    g.bench_function("b5r", |b| b.iter(|| b5r::from_slice(black_box(&bytes)).unwrap()));
    g.finish();

    let mut g = c.benchmark_group("write");
    g.throughput(Throughput::Elements(samples as u64));
    g.bench_function("b5r", |b| b.iter(|| Format::B5r.write_string(black_box(&test)).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
