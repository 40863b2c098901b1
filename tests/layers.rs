//! The crate's layering (docs/architecture.md): no module imports another that imports it back,
//! at the level of the crate's top modules and of the files inside each module. The import
//! graph is read from the source: every `crate::a::b` and `super::x` path outside the files'
//! unit tests, `use` groups (`crate::a::{b, c::d}`) expanded.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

const SRC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/src");

/// Module path (`sim::run`, `servo`, `` for the crate root) of every file under `src/`.
fn modules(dir: &Path, prefix: &[String], out: &mut BTreeMap<String, String>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        if path.is_dir() {
            let mut p = prefix.to_vec();
            p.push(name);
            modules(&path, &p, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let mut p = prefix.to_vec();
            if !["mod", "lib", "main"].contains(&name.as_str()) {
                p.push(name);
            }
            out.insert(p.join("::"), std::fs::read_to_string(&path).unwrap());
        }
    }
}

/// The source without comments and without the items only tests build (`#[cfg(test)]`: unit
/// tests, the GPU stages' CPU twins, tables checked by tests), which are no layer of the crate.
fn code(text: &str) -> String {
    let text = text
        .lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = String::new();
    let mut rest = text.as_str();
    while let Some(i) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..i]);
        let item = &rest[i..];
        // The gated item ends at its first `;` outside brackets or at the `}` closing its body.
        let mut depth = 0;
        let mut end = item.len();
        for (k, ch) in item.char_indices() {
            match ch {
                '{' | '(' | '[' => depth += 1,
                ')' | ']' => depth -= 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = k + 1;
                        break;
                    }
                }
                ';' if depth == 0 => {
                    end = k + 1;
                    break;
                }
                _ => {}
            }
        }
        rest = &item[end..];
    }
    out.push_str(rest);
    out
}

/// Every path that starts with `crate::` or `super::`, with `{...}` groups expanded.
fn paths(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let rest: String = bytes[i..bytes.len().min(i + 7)].iter().collect();
        let starts = (rest.starts_with("crate::") || rest.starts_with("super::"))
            && (i == 0 || !(bytes[i - 1].is_alphanumeric() || bytes[i - 1] == '_'));
        if !starts {
            i += 1;
            continue;
        }
        let (path, end) = read_path(&bytes, i);
        out.extend(path);
        i = end;
    }
    out
}

/// Reads the path at `start` (identifiers and `::`, then possibly a `{...}` group).
fn read_path(c: &[char], start: usize) -> (Vec<String>, usize) {
    let mut i = start;
    let mut prefix = String::new();
    while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_' || c[i] == ':') {
        prefix.push(c[i]);
        i += 1;
    }
    if i < c.len() && c[i] == '{' && prefix.ends_with("::") {
        // A group: split its top level by commas.
        let mut depth = 0;
        let mut item = String::new();
        let mut items = Vec::new();
        i += 1;
        while i < c.len() {
            match c[i] {
                '{' => depth += 1,
                '}' if depth == 0 => break,
                '}' => depth -= 1,
                ',' if depth == 0 => items.push(std::mem::take(&mut item)),
                _ => {}
            }
            item.push(c[i]);
            i += 1;
        }
        items.push(item);
        let mut out = Vec::new();
        for it in items {
            let it: String = it.chars().filter(|ch| !ch.is_whitespace()).collect();
            let it = it.trim_start_matches(',').to_string();
            if it.is_empty() || it == "self" {
                out.push(prefix.trim_end_matches("::").to_string());
                continue;
            }
            let chars: Vec<char> = format!("{prefix}{it}").chars().collect();
            out.extend(read_path(&chars, 0).0);
        }
        return (out, i);
    }
    (vec![prefix.trim_end_matches(':').to_string()], i)
}

/// The module a path names: its longest prefix that is a module.
fn module_of(path: &[&str], mods: &BTreeMap<String, String>) -> Option<String> {
    (1..=path.len())
        .rev()
        .map(|n| path[..n].join("::"))
        .find(|m| mods.contains_key(m))
}

fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let mut mods = BTreeMap::new();
    modules(Path::new(SRC), &[], &mut mods);
    mods.remove("cli");
    mods.retain(|m, _| !m.starts_with("cli::"));
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (m, text) in &mods {
        let here: Vec<&str> = if m.is_empty() {
            vec![]
        } else {
            m.split("::").collect()
        };
        for p in paths(&code(text)) {
            let parts: Vec<&str> = p.split("::").collect();
            let abs: Vec<&str> = if parts[0] == "crate" {
                parts[1..].to_vec()
            } else {
                // `super::` from a file is its parent module (a `mod.rs` is its module itself).
                let mut base = here.clone();
                let mut rest = &parts[..];
                while rest.first() == Some(&"super") {
                    base.pop();
                    rest = &rest[1..];
                }
                base.extend_from_slice(rest);
                base
            };
            if let Some(target) = module_of(&abs, &mods)
                && &target != m
                && !target.is_empty()
                && !m.is_empty()
            {
                g.entry(m.clone()).or_default().insert(target);
            }
        }
    }
    g
}

/// A cycle in `g`, if any, as the list of its nodes.
fn find_cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        u: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(u.to_string(), 1);
        stack.push(u.to_string());
        for v in g.get(u).into_iter().flatten() {
            match state.get(v) {
                Some(1) => {
                    let i = stack.iter().position(|s| s == v).unwrap();
                    let mut c = stack[i..].to_vec();
                    c.push(v.clone());
                    return Some(c);
                }
                None => {
                    if let Some(c) = visit(v, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(u.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for u in g.keys() {
        if !state.contains_key(u)
            && let Some(c) = visit(u, g, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

/// A file may use its own module's root (`mod.rs` re-exports) and its submodules; that edge is
/// no layering question, so edges between a module and its own ancestors are left out.
fn without_ancestry(g: &BTreeMap<String, BTreeSet<String>>) -> BTreeMap<String, BTreeSet<String>> {
    g.iter()
        .map(|(a, ds)| {
            let ds = ds
                .iter()
                .filter(|b| !b.starts_with(&format!("{a}::")) && !a.starts_with(&format!("{b}::")))
                .cloned()
                .collect();
            (a.clone(), ds)
        })
        .collect()
}

#[test]
fn top_modules_form_no_cycle() {
    let g = graph();
    let top = |m: &str| m.split("::").next().unwrap().to_string();
    let mut t: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, ds) in &g {
        for b in ds {
            if top(a) != top(b) {
                t.entry(top(a)).or_default().insert(top(b));
            }
        }
    }
    assert!(t.contains_key("sim"), "the graph was read: {t:?}");
    assert_eq!(
        find_cycle(&t),
        None,
        "top-level modules importing each other"
    );
}

#[test]
fn files_form_no_cycle() {
    let g = without_ancestry(&graph());
    assert!(g.values().map(BTreeSet::len).sum::<usize>() > 50, "{g:?}");
    assert_eq!(find_cycle(&g), None, "files importing each other");
}

#[test]
fn the_reader_sees_groups_and_super() {
    let p = paths("use crate::a::{b, c::{d, e}};\nuse super::x::Y;\nfn f() { crate::z::w(); }");
    assert_eq!(
        p,
        [
            "crate::a::b",
            "crate::a::c::d",
            "crate::a::c::e",
            "super::x::Y",
            "crate::z::w"
        ]
    );
}
