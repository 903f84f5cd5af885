//! Prints `docs/diagnostics.md`: `cargo run -p ballbar-diagnose --example rules_doc > docs/diagnostics.md`.

fn main() {
    print!("{}", ballbar_diagnose::rules_markdown());
}
