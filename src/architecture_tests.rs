//! The layering of `docs/architecture.md`, checked on the source itself: every module imports
//! only from the layers below it, and no two modules import each other, directly or round a
//! longer loop. A `use` that breaks either rule fails this test with the file and the path.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library's top-level modules, lowest layer first. A module may import from the ones
/// before it, never from itself-or-later ones (its own submodules aside).
const LAYERS: &[&str] = &[
    "signal",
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

/// The source without comments, string and char literals, and every item marked
/// `#[cfg(test)]` (a `mod tests { … }`, a test-only helper function or struct, `mod x;`): all the
/// code the library is built from, however far down the file it stands.
fn code_of(text: &str) -> String {
    let stripped = strip_comments_and_strings(text);
    let mut out = String::with_capacity(stripped.len());
    let mut rest = stripped.as_str();
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        rest = skip_item(&rest[at + "#[cfg(test)]".len()..]);
    }
    out.push_str(rest);
    out
}

/// `code` after its first item: up to its `;` or the brace that closes its body, whichever
/// comes first (further attributes of the item included).
fn skip_item(code: &str) -> &str {
    let mut depth = 0usize;
    for (i, c) in code.char_indices() {
        match c {
            ';' if depth == 0 => return &code[i + 1..],
            '{' => depth += 1,
            '}' => {
                depth = depth.saturating_sub(1);
                if depth == 0 {
                    return &code[i + 1..];
                }
            }
            _ => {}
        }
    }
    ""
}

/// `text` with `//` and `/* */` comments, string literals (raw ones too) and char literals
/// blanked out, so that neither a path in a doc comment nor a brace in a string counts.
fn strip_comments_and_strings(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        let next = b.get(i + 1).copied();
        match (b[i], next) {
            ('/', Some('/')) => {
                while i < b.len() && b[i] != '\n' {
                    i += 1;
                }
            }
            ('/', Some('*')) => {
                let mut depth = 0;
                while i < b.len() {
                    if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                        depth += 1;
                        i += 2;
                    } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                        depth -= 1;
                        i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        i += 1;
                    }
                }
            }
            ('r', Some('#' | '"')) if i == 0 || !is_ident(b[i - 1]) => {
                let hashes = b[i + 1..].iter().take_while(|c| **c == '#').count();
                if b.get(i + 1 + hashes) != Some(&'"') {
                    out.push(b[i]);
                    i += 1;
                    continue;
                }
                i += hashes + 2;
                while i < b.len() {
                    if b[i] == '"'
                        && b[i + 1..]
                            .iter()
                            .take(hashes)
                            .filter(|c| **c == '#')
                            .count()
                            == hashes
                    {
                        i += 1 + hashes;
                        break;
                    }
                    i += 1;
                }
            }
            ('"', _) => {
                i += 1;
                while i < b.len() && b[i] != '"' {
                    i += if b[i] == '\\' { 2 } else { 1 };
                }
                i += 1;
            }
            // A char literal ('x', '\n', '{'), not a lifetime ('a).
            ('\'', _) if b.get(i + 2) == Some(&'\'') || next == Some('\\') => {
                i += 1;
                while i < b.len() && b[i] != '\'' {
                    i += if b[i] == '\\' { 2 } else { 1 };
                }
                i += 1;
            }
            (c, _) => {
                out.push(c);
                i += 1;
            }
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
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

/// The may-import table of `docs/architecture.md`: layer → the layers it may import. The
/// column reads `—` (nothing), `the library` (every layer), `everything above but X and Y` (the
/// rows above it less those) or a comma-separated list of layers.
fn may_import_table() -> BTreeMap<String, BTreeSet<String>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/architecture.md");
    let text = std::fs::read_to_string(&path).expect("docs/architecture.md is readable");
    let rows: Vec<Vec<String>> = text
        .lines()
        .skip_while(|l| !l.starts_with("| layer |"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect();
    assert!(!rows.is_empty(), "no layer table in {}", path.display());
    let names: Vec<String> = rows.iter().map(|r| r[0].clone()).collect();
    let mut table = BTreeMap::new();
    for (i, row) in rows.iter().enumerate() {
        let cell = row.last().expect("a may-import column").as_str();
        let allowed: BTreeSet<String> = if cell == "—" {
            BTreeSet::new()
        } else if cell == "the library" {
            names.iter().cloned().collect()
        } else if let Some(but) = cell.strip_prefix("everything above but ") {
            let left_out: Vec<&str> = but.split([' ', ',']).filter(|w| *w != "and").collect();
            names[..i]
                .iter()
                .filter(|n| !left_out.contains(&n.as_str()))
                .cloned()
                .collect()
        } else {
            cell.split(',').map(|w| w.trim().to_string()).collect()
        };
        for a in &allowed {
            assert!(
                names.contains(a),
                "{}: may import `{a}`, not a layer",
                row[0]
            );
        }
        table.insert(row[0].clone(), allowed);
    }
    table
}

#[test]
fn modules_import_only_what_the_layer_table_allows() {
    let table = may_import_table();
    for l in LAYERS {
        assert!(
            table.contains_key(*l),
            "layer {l} is not in docs/architecture.md's table"
        );
    }
    let mut wrong = Vec::new();
    for (module, deps) in import_graph() {
        let top = module.split("::").next().unwrap_or(&module);
        let allowed = &table[top];
        for dep in deps {
            let dep_top = dep.split("::").next().unwrap_or(&dep);
            if dep_top != top && !allowed.contains(dep_top) {
                wrong.push(format!(
                    "{module} imports {dep}: {top} may import {}",
                    allowed.iter().cloned().collect::<Vec<_>>().join(", ")
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports the table of docs/architecture.md does not allow:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn test_code_is_left_out_wherever_it_stands() {
    let code = "use crate::model::A;\n#[cfg(test)]\nfn helper() { crate::twin::X; }\n\
                fn late() { let s = \"crate::rig::Y {\"; crate::daq::Z; }\n\
                #[cfg(test)]\nmod tests { fn t() { crate::board::B; } }\n\
                /* crate::plot::C */ fn after() { crate::analysis::D; let c = '{'; }\n";
    let paths = named_paths("diagnostics", false, &code_of(code));
    assert_eq!(
        paths,
        ["model::A", "daq::Z", "analysis::D"],
        "code after the first test item is read, test items, strings and comments are not"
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
