//! Tidy checks of the architecture invariants in `docs/ARCHITECTURE.md`:
//! dependency directions, which crate may name which library, file headers,
//! and the test-style rules.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() && name != "target" && !name.starts_with('.') {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The `[dependencies]` section of a crate's manifest (not dev-dependencies).
fn dependencies(krate: &str) -> String {
    let toml = read(&root().join("crates").join(krate).join("Cargo.toml"));
    let Some(start) = toml.find("[dependencies]") else { return String::new() };
    let rest = &toml[start + "[dependencies]".len()..];
    rest[..rest.find("\n[").unwrap_or(rest.len())].to_string()
}

fn names(deps: &str, lib: &str) -> bool {
    deps.lines().any(|l| {
        l.trim_start().starts_with(&format!("{lib}."))
            || l.trim_start().starts_with(&format!("{lib} "))
    })
}

const CRATES: [&str; 5] =
    ["ballbar-data", "ballbar-fit", "ballbar-diagnose", "ballbar-sim", "ballbar-cli"];

#[test]
fn only_fit_and_sim_use_the_numeric_libraries() {
    for k in CRATES {
        let deps = dependencies(k);
        for lib in ["nalgebra", "faer", "rustfft", "pulp"] {
            if names(&deps, lib) {
                assert!(matches!(k, "ballbar-fit" | "ballbar-sim"), "{k} depends on {lib}");
            }
        }
    }
}

#[test]
fn only_the_cli_uses_anyhow() {
    for k in CRATES {
        if names(&dependencies(k), "anyhow") {
            assert_eq!(k, "ballbar-cli", "{k} depends on anyhow");
        }
    }
}

#[test]
fn dependencies_point_down() {
    let deps = |k| dependencies(k);
    assert!(
        !names(&deps("ballbar-data"), "ballbar-fit")
            && !names(&deps("ballbar-data"), "ballbar-sim")
    );
    for k in ["ballbar-fit", "ballbar-diagnose"] {
        assert!(!names(&deps("ballbar-sim"), k), "ballbar-sim must not depend on {k}");
    }
    assert!(!names(&deps("ballbar-fit"), "ballbar-diagnose"));
    for k in CRATES {
        assert!(!names(&deps(k), "ballbar-cli"), "{k} depends on the CLI");
    }
}

#[test]
fn library_sources_do_no_file_io_beyond_from_path() {
    // The readers' from_path helpers and read_path are the one exception.
    let allowed = ["b5r/mod.rs", "csv.rs", "json.rs", "lib.rs"];
    for k in ["ballbar-data", "ballbar-fit", "ballbar-diagnose", "ballbar-sim"] {
        let mut files = Vec::new();
        rust_files(&root().join("crates").join(k).join("src"), &mut files);
        for f in files {
            let text = read(&f);
            let rel = f.strip_prefix(root().join("crates").join(k).join("src")).unwrap();
            let rel = rel.to_string_lossy().replace('\\', "/");
            if text.contains("std::fs") || text.contains("File::") {
                assert!(
                    k == "ballbar-data" && allowed.contains(&rel.as_str()),
                    "{k}/src/{rel} does file I/O"
                );
            }
        }
    }
}

#[test]
fn every_source_file_has_a_header_and_no_forbidden_test_attributes() {
    let mut files = Vec::new();
    for d in ["crates", "src", "tests", "benches", "fuzz"] {
        rust_files(&root().join(d), &mut files);
    }
    assert!(files.len() > 10);
    let (sp, ig) = (concat!("#[should", "_panic"), concat!("#[ig", "nore"));
    for f in files {
        let text = read(&f);
        assert!(text.starts_with("//!"), "{} has no //! header", f.display());
        assert!(
            !text.contains(sp) && !text.contains(ig),
            "{} uses a forbidden attribute",
            f.display()
        );
    }
}

#[test]
fn architecture_doc_names_every_crate() {
    let doc = read(&root().join("docs/ARCHITECTURE.md"));
    for k in CRATES {
        assert!(doc.contains(&format!("crates/{k}")), "docs/ARCHITECTURE.md does not map {k}");
    }
}
