//! The layering of `docs/architecture.md`, checked on the source itself: every module imports
//! only from the layers below it, and no two modules import each other, directly or round a
//! longer loop. A `use` that breaks either rule fails this test with the file and the path.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library's top-level modules, lowest layer first. A module may import from the ones
/// before it, never from itself-or-later ones (its own submodules aside).
const LAYERS: &[&str] = &[
    "model",
    "drivetrain",
    "analysis",
    "daq",
    "diagnostics",
    "input",
    "alarm",
    "stream",
    "record",
    "rig",
    "twin",
    "board",
    "plot",
];

/// Every `.rs` file under `dir` with its module path (`diagnostics::pipeline::speed`).
fn modules(root: &Path) -> BTreeMap<String, PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("src is readable").flatten() {
            let p = entry.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(root, &mut files);
    let mut out = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(root).expect("under src").with_extension("");
        let mut parts: Vec<String> = rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        if parts.last().is_some_and(|p| p == "mod") {
            parts.pop();
        }
        let name = parts.join("::");
        let is_test = parts
            .last()
            .is_some_and(|p| p == "tests" || p.ends_with("_tests"));
        if matches!(name.as_str(), "lib" | "main") || name.starts_with("cli") || is_test {
            continue;
        }
        out.insert(name, f);
    }
    // Modules that exist only in test builds (`#[cfg(test)] mod x;` in their parent) are tests.
    let test_only: Vec<String> = out
        .iter()
        .flat_map(|(name, file)| {
            let text = std::fs::read_to_string(file).unwrap_or_default();
            let lines: Vec<&str> = text.lines().map(str::trim).collect();
            let name = name.clone();
            lines
                .windows(2)
                .filter(|w| w[0] == "#[cfg(test)]")
                .filter_map(|w| {
                    w[1].strip_prefix("mod ")?
                        .strip_suffix(';')
                        .map(String::from)
                })
                .map(|child| format!("{name}::{child}"))
                .collect::<Vec<_>>()
        })
        .collect();
    for m in test_only {
        out.remove(&m);
    }
    out
}

/// The source without comments, string literals and the `#[cfg(test)]` part.
fn code_of(text: &str) -> String {
    let body = text.split("#[cfg(test)]").next().unwrap_or("");
    let mut out = String::with_capacity(body.len());
    for line in body.lines() {
        let line = line.split("//").next().unwrap_or("");
        let mut in_str = false;
        for c in line.chars() {
            if c == '"' {
                in_str = !in_str;
            } else if !in_str {
                out.push(c);
            }
        }
        out.push('\n');
    }
    out
}

/// The paths a module names (`crate::…`, `super::…`, `self::…`), absolute, with `{…}` groups
/// expanded one level.
fn named_paths(module: &str, is_dir_module: bool, code: &str) -> Vec<String> {
    let own: Vec<&str> = if module.is_empty() {
        vec![]
    } else {
        module.split("::").collect()
    };
    // `super` of a file module is its parent; of a `mod.rs`, the parent of its folder.
    let parent: Vec<&str> = own[..own.len().saturating_sub(1)].to_vec();
    let _ = is_dir_module;
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let bytes: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts_word = i == 0 || !ident(bytes[i - 1]) && bytes[i - 1] != ':';
        let rest: String = bytes[i..bytes.len().min(i + 7)].iter().collect();
        let base = ["crate::", "super::", "self::"]
            .into_iter()
            .find(|b| starts_word && rest.starts_with(b));
        let Some(base) = base else {
            i += 1;
            continue;
        };
        i += base.len();
        let start = i;
        while i < bytes.len() && (ident(bytes[i]) || bytes[i] == ':') {
            i += 1;
        }
        let path: String = bytes[start..i].iter().collect();
        let path = path.trim_end_matches(':').to_string();
        let prefix: Vec<String> = match base {
            "crate::" => vec![],
            "super::" => parent.iter().map(|s| s.to_string()).collect(),
            _ => own.iter().map(|s| s.to_string()).collect(),
        };
        let join = |tail: &str| {
            let mut p = prefix.clone();
            p.extend(tail.split("::").filter(|s| !s.is_empty()).map(String::from));
            p.join("::")
        };
        out.push(join(&path));
        if i < bytes.len() && bytes[i] == '{' {
            let close = bytes[i..]
                .iter()
                .position(|&c| c == '}')
                .map_or(bytes.len(), |k| i + k);
            let group: String = bytes[i + 1..close].iter().collect();
            for item in group.split(',') {
                let first = item.trim().split([' ', '{']).next().unwrap_or("");
                if !first.is_empty() && first != "self" && first != "*" {
                    out.push(join(&format!("{path}::{first}")));
                }
            }
            i = close;
        }
    }
    out
}

/// The longest known module that `path` starts with.
fn resolve<'a>(path: &str, known: &'a BTreeMap<String, PathBuf>) -> Option<&'a str> {
    let segs: Vec<&str> = path.split("::").collect();
    (1..=segs.len())
        .rev()
        .map(|n| segs[..n].join("::"))
        .find_map(|m| known.get_key_value(&m).map(|(k, _)| k.as_str()))
}

/// Module → the modules it imports (its own ancestors and descendants left out).
fn import_graph() -> BTreeMap<String, BTreeSet<String>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let known = modules(&root);
    let mut graph = BTreeMap::new();
    for (module, file) in &known {
        let text = std::fs::read_to_string(file).expect("source is readable");
        let is_dir = file.ends_with("mod.rs");
        let mut deps = BTreeSet::new();
        for path in named_paths(module, is_dir, &code_of(&text)) {
            if let Some(target) = resolve(&path, &known) {
                let related = target == module
                    || module.starts_with(&format!("{target}::"))
                    || target.starts_with(&format!("{module}::"));
                if !related {
                    deps.insert(target.to_string());
                }
            }
        }
        graph.insert(module.clone(), deps);
    }
    graph
}

fn layer(module: &str) -> Option<usize> {
    let top = module.split("::").next().unwrap_or(module);
    LAYERS.iter().position(|l| *l == top)
}

#[test]
fn every_top_level_module_has_a_layer() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for module in modules(&root).keys() {
        assert!(layer(module).is_some(), "{module}: not in LAYERS");
    }
}

#[test]
fn modules_import_only_from_lower_layers() {
    let mut wrong = Vec::new();
    for (module, deps) in import_graph() {
        let own = layer(&module).expect("layered");
        for dep in deps {
            let other = layer(&dep).expect("layered");
            let same_top = module.split("::").next() == dep.split("::").next();
            if !same_top && other >= own {
                wrong.push(format!("{module} imports {dep}"));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports against the layering:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    let graph = import_graph();
    // A module is on a cycle when it reaches itself.
    let mut cycles = Vec::new();
    for start in graph.keys() {
        let mut seen = BTreeSet::new();
        let mut stack: Vec<&String> = graph[start].iter().collect();
        while let Some(m) = stack.pop() {
            if m == start {
                cycles.push(start.clone());
                break;
            }
            if seen.insert(m.clone()) {
                stack.extend(graph.get(m).into_iter().flatten());
            }
        }
    }
    assert!(cycles.is_empty(), "modules on an import cycle: {cycles:?}");
}

#[test]
fn the_checker_sees_imports() {
    // The checker itself: a path through `super` and a group resolve to their modules.
    let code = "use super::{report::Diagnosis, tach::Gap};\nuse crate::model::Config;";
    let paths = named_paths("diagnostics::pipeline", true, code);
    assert!(
        paths.contains(&"diagnostics::report::Diagnosis".to_string()),
        "{paths:?}"
    );
    assert!(
        paths.contains(&"diagnostics::tach::Gap".to_string()),
        "{paths:?}"
    );
    assert!(paths.contains(&"model::Config".to_string()), "{paths:?}");
    let graph = import_graph();
    assert!(graph["diagnostics::pipeline"].contains("diagnostics::report"));
}
