//! Tidy checks of the architecture invariants in `docs/ARCHITECTURE.md`:
//! dependency directions, which crate and which source file may name which
//! library (read from the sources' parsed paths, not their text), that
//! every path the document names exists, file headers, and the test-style
//! rules.

mod paths;

use std::path::{Path, PathBuf};

use paths::named_paths;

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

/// The one crate that is not part of the product: where tests, examples and
/// benches find the shared real recordings. Only dev-dependencies name it.
const TEST_SUPPORT: &str = "ballbar-testdata";

/// The sources of one crate (`src/` only) with their paths from the root.
fn sources(krate: &str) -> Vec<(String, Vec<String>)> {
    let mut files = Vec::new();
    rust_files(&root().join("crates").join(krate).join("src"), &mut files);
    files
        .into_iter()
        .map(|f| {
            let rel = f.strip_prefix(root()).unwrap().to_string_lossy().replace('\\', "/");
            let named = named_paths(&read(&f)).unwrap_or_else(|e| panic!("{rel}: {e}"));
            (rel, named)
        })
        .collect()
}

fn names_path(named: &[String], prefix: &str) -> bool {
    named.iter().any(|p| p == prefix || p.starts_with(&format!("{prefix}::")))
}

#[test]
fn every_crate_is_known() {
    for e in std::fs::read_dir(root().join("crates")).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        assert!(
            CRATES.contains(&name.as_str()) || name == TEST_SUPPORT,
            "crates/{name} is not in the tidy checks' list (tests/tidy/mod.rs)"
        );
    }
    for k in CRATES {
        assert!(!names(&dependencies(k), TEST_SUPPORT), "{k} depends on {TEST_SUPPORT}");
    }
}

#[test]
fn only_fit_uses_the_numeric_libraries() {
    for k in CRATES {
        let deps = dependencies(k);
        for lib in ["nalgebra", "faer", "rustfft", "pulp"] {
            if names(&deps, lib) {
                assert_eq!(k, "ballbar-fit", "{k} depends on {lib}");
            }
        }
        // The optimiser of the drive's identification, the simulator's.
        for lib in ["argmin", "argmin-math"] {
            if names(&deps, lib) {
                assert_eq!(k, "ballbar-sim", "{k} depends on {lib}");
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
        if k != "ballbar-cli" {
            for (f, named) in sources(k) {
                assert!(!names_path(&named, "anyhow"), "{f} names anyhow");
            }
        }
    }
}

/// The table under "the numeric libraries are named only where" in
/// docs/ARCHITECTURE.md: each library with the source paths (files, or
/// folders ending in `/`) that may name it.
fn numeric_library_table() -> Vec<(String, Vec<String>)> {
    let doc = read(&root().join("docs/ARCHITECTURE.md"));
    let start = doc.find("| library | named only in |").expect("the numeric libraries' table");
    doc[start..]
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            let places = cells[1].split(',').map(|c| c.trim().trim_matches('`').to_string());
            (cells[0].to_string(), places.collect())
        })
        .collect()
}

#[test]
fn numeric_libraries_are_named_only_where_the_architecture_says() {
    let table = numeric_library_table();
    let libs: Vec<&str> = table.iter().map(|(l, _)| l.as_str()).collect();
    assert_eq!(libs, ["faer", "nalgebra", "rustfft", "pulp", "argmin"], "the table's libraries");
    for (lib, places) in &table {
        for place in places {
            assert!(
                root().join(place).exists(),
                "ARCHITECTURE lets {lib} in {place}, which does not exist"
            );
        }
        let mut seen = false;
        for k in CRATES {
            for (f, named) in sources(k) {
                if names_path(&named, lib) {
                    seen = true;
                    let allowed = places.iter().any(|p| {
                        if p.ends_with('/') { f.starts_with(p.as_str()) } else { f == *p }
                    });
                    assert!(
                        allowed,
                        "{f} names {lib}; docs/ARCHITECTURE.md allows it only in {places:?}"
                    );
                }
            }
        }
        assert!(seen, "no source names {lib}: drop it from the table and the manifests");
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
    // The readers' from_path helpers and the bounded reads are the one
    // exception.
    let allowed = ["b5r/mod.rs", "csv.rs", "json.rs", "lib.rs"]
        .map(|f| format!("crates/ballbar-data/src/{f}"));
    let io = ["std::fs", "std::net", "std::process", "std::io::stdin", "std::io::stdout"];
    for k in ["ballbar-data", "ballbar-fit", "ballbar-diagnose", "ballbar-sim"] {
        for (f, named) in sources(k) {
            if let Some(p) = io.iter().find(|p| names_path(&named, p)) {
                assert!(allowed.contains(&f), "{f} does file or process I/O ({p})");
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
    for k in CRATES.iter().chain([&TEST_SUPPORT]) {
        assert!(
            doc.contains(&format!("### `crates/{k}`")),
            "docs/ARCHITECTURE.md does not map {k}"
        );
    }
}

/// Every path in backticks in docs/ARCHITECTURE.md exists: from the root,
/// or inside the crate whose section (`### `crates/…``) names it.
#[test]
fn every_path_the_architecture_names_exists() {
    let doc = read(&root().join("docs/ARCHITECTURE.md"));
    let mut section = root();
    let mut checked = 0;
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix("### `").and_then(|h| h.strip_suffix('`')) {
            section = root().join(h);
        }
        for (i, span) in line.split('`').enumerate() {
            let is_path = i % 2 == 1
                && !span.is_empty()
                && span.chars().all(|c| c.is_ascii_alphanumeric() || "_-./".contains(c))
                && (span.contains('/') || span.ends_with(".rs") || span.ends_with(".md"))
                && !span.starts_with("../")
                && !span.contains("*");
            if is_path {
                checked += 1;
                assert!(
                    root().join(span).exists() || section.join(span).exists(),
                    "docs/ARCHITECTURE.md names `{span}`, which does not exist"
                );
            }
        }
    }
    assert!(checked > 20, "only {checked} paths found in docs/ARCHITECTURE.md");
}
