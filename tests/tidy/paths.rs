//! The paths a Rust source file names, as the compiler would see them:
//! `use` trees expanded (`use std::{fs, io}` names `std::fs` and `std::io`),
//! and every path in expressions, types, patterns and macro calls with its
//! first segment resolved through the file's `use` aliases, so that
//! `use std::fs as f; f::read(…)` names `std::fs::read`. Text inside
//! comments and string literals is not a path.

use std::collections::HashMap;

use syn::visit::Visit;

/// Every path the file names, each as its segments joined by `::`.
pub fn named_paths(source: &str) -> Result<Vec<String>, syn::Error> {
    let file = syn::parse_file(source)?;
    let mut v = Paths::default();
    v.visit_file(&file);
    // Aliases from anywhere in the file resolve the first segment of every
    // other path (a conservative reading: a module-local `use` counts for
    // the whole file).
    let mut out = v.uses.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    let aliases: HashMap<&str, &str> =
        v.uses.iter().filter_map(|(p, alias)| Some((alias.as_deref()?, p.as_str()))).collect();
    for p in &v.paths {
        let (first, rest) = p.split_once("::").map_or((p.as_str(), None), |(a, b)| (a, Some(b)));
        match (aliases.get(first), rest) {
            (Some(full), Some(rest)) => out.push(format!("{full}::{rest}")),
            (Some(full), None) => out.push((*full).to_string()),
            (None, _) => out.push(p.clone()),
        }
    }
    Ok(out)
}

#[derive(Default)]
struct Paths {
    /// Expanded `use` paths with the name they bind (none for a glob).
    uses: Vec<(String, Option<String>)>,
    paths: Vec<String>,
}

fn expand(tree: &syn::UseTree, prefix: &str, out: &mut Vec<(String, Option<String>)>) {
    let join = |s: &str| if prefix.is_empty() { s.to_string() } else { format!("{prefix}::{s}") };
    match tree {
        syn::UseTree::Path(p) => expand(&p.tree, &join(&p.ident.to_string()), out),
        syn::UseTree::Name(n) if n.ident == "self" => {
            let alias = prefix.rsplit("::").next().map(str::to_string);
            out.push((prefix.to_string(), alias));
        }
        syn::UseTree::Name(n) => out.push((join(&n.ident.to_string()), Some(n.ident.to_string()))),
        syn::UseTree::Rename(r) => {
            let full =
                if r.ident == "self" { prefix.to_string() } else { join(&r.ident.to_string()) };
            out.push((full, Some(r.rename.to_string())));
        }
        syn::UseTree::Glob(_) => out.push((join("*"), None)),
        syn::UseTree::Group(g) => g.items.iter().for_each(|t| expand(t, prefix, out)),
    }
}

fn path_string(p: &syn::Path) -> String {
    // `::std::fs` and `std::fs` name the same crate path.
    p.segments.iter().map(|s| s.ident.to_string()).collect::<Vec<_>>().join("::")
}

impl<'ast> Visit<'ast> for Paths {
    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        expand(&u.tree, "", &mut self.uses);
    }

    fn visit_path(&mut self, p: &'ast syn::Path) {
        self.paths.push(path_string(p));
        syn::visit::visit_path(self, p);
    }

    fn visit_macro(&mut self, m: &'ast syn::Macro) {
        self.paths.push(path_string(&m.path));
        // The tokens of a macro call are parsed as expressions where they
        // are (`format!`, `assert!`, `vec!` …), so paths inside count too.
        if let Ok(args) = m.parse_body_with(
            syn::punctuated::Punctuated::<syn::Expr, syn::Token![,]>::parse_terminated,
        ) {
            args.iter().for_each(|e| self.visit_expr(e));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::named_paths;

    fn names(src: &str, path: &str) -> bool {
        named_paths(src).unwrap().iter().any(|p| p == path || p.starts_with(&format!("{path}::")))
    }

    #[test]
    fn use_groups_aliases_and_macros_are_resolved() {
        assert!(names("use std::{fs, io};", "std::fs"));
        assert!(names(
            "use std::{io::{self, Read}, fs as f}; fn x() { f::read(\"a\"); }",
            "std::fs::read"
        ));
        assert!(names(
            "use std::fs; fn x() { let _ = fs::read_to_string(\"a\"); }",
            "std::fs::read_to_string"
        ));
        assert!(names("fn x() { let _ = std::fs::File::open(\"a\"); }", "std::fs::File::open"));
        assert!(names("use std::fs::File; fn x() { File::open(\"a\"); }", "std::fs::File::open"));
        assert!(names("fn x() { println!(\"{}\", ::std::fs::read(\"a\").is_ok()); }", "std::fs"));
        assert!(names("use std::fs::*;", "std::fs"));
        assert!(names("fn x() -> nalgebra::DMatrix<f64> { todo() }", "nalgebra"));
        assert!(!names("// std::fs::read\nfn x() { let _ = \"std::fs\"; }", "std::fs"));
        assert!(!names("use std::io::Write;", "std::fs"));
    }
}
