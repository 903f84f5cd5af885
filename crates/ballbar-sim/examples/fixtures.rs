//! Writes the simulator's fixtures into a folder (default `fixtures`).
//!
//! `cargo run --release -p ballbar-sim --example fixtures -- fixtures`
//!
//! One `.b5r` per paper scenario and per listed healthy scenario, seed 1,
//! and `healthy.csv` in the CSV format. Deterministic: the same command
//! writes the same bytes.

use std::path::PathBuf;

use ballbar_data::{b5r, csv};
use ballbar_sim::scenario;

const B5R: [&str; 9] = [
    "paper-initial",
    "paper-encoder-adjusted",
    "paper-backlash-compensated",
    "paper-retuned",
    "healthy",
    "backlash-x",
    "squareness",
    "servo-mismatch",
    "partial-zx",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "fixtures".into()));
    std::fs::create_dir_all(&dir)?;
    for name in B5R {
        let s = scenario(name)?;
        let mut t = ballbar_sim::simulate(&s.machine, &s.test)?;
        t.machine = format!("ballbar-sim scenario {name}");
        t.comment = s.description.to_string();
        std::fs::write(dir.join(format!("{name}.b5r")), b5r::to_string(&t)?)?;
        if name == "healthy" {
            std::fs::write(dir.join("healthy.csv"), csv::to_string(&t)?)?;
        }
        eprintln!("wrote {}/{name}.b5r", dir.display());
    }
    Ok(())
}
