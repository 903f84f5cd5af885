//! `docs/diagnostics.md` is generated from the rules and kept current.

#[test]
fn the_rule_documentation_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/diagnostics.md");
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    let generated = ballbar_diagnose::rules_markdown();
    assert!(
        committed == generated,
        "docs/diagnostics.md is stale: run `cargo run -p ballbar-diagnose --example rules_doc > docs/diagnostics.md`"
    );
    for r in ballbar_diagnose::RULES {
        assert!(generated.contains(&format!("(`{}`)", r.id)));
    }
}
