//! Target `config`: the configuration loader (file text, presets, `section.key=value`
//! overrides) and the model built from what it accepts.

use std::sync::OnceLock;

use geartwin::model::config::Section;
use geartwin::model::{Config, ConfigError, GearModel, Preset};
use proptest::prelude::*;

use crate::mutate::{apply_bytes, byte_mut, ByteMut};
use crate::support::{self, guard, run, tally};

/// The sections and keys of the file format, as serde knows them.
fn sections() -> &'static [Section] {
    Config::sections()
}

/// The section called `name`, if the format has one.
fn section(name: &str) -> Option<&'static Section> {
    sections().iter().find(|s| s.name == name)
}

/// Keys of one section that a relation check may name when another key of it changed.
fn related(named: &str, error_key: &str) -> bool {
    let (section, key) = named.split_once('.').unwrap_or((named, ""));
    match error_key {
        "transmission_error.phases_rad" => section == "transmission_error",
        "defect.tooth" => section == "defect" || key == "teeth",
        "mesh.contact_ratio" => named == "mesh.contact_ratio",
        _ => false,
    }
}

/// What the loader said about a configuration in which `named` (`section.key`, if one) was the
/// key that changed.
pub fn check_loaded(result: &Result<Config, ConfigError>, named: Option<&str>) {
    match result {
        Ok(c) => check_config(c),
        Err(e) => check_error(e, named),
    }
}

/// An error names what was wrong; the loader never reports an internal error.
pub fn check_error(e: &ConfigError, named: Option<&str>) {
    let text = e.to_string();
    assert!(!text.trim().is_empty(), "empty error");
    match e {
        ConfigError::Internal(why) => panic!("internal error from the loader: {why}"),
        ConfigError::Impossible(_) => panic!("the loader does not derive anything: {text}"),
        ConfigError::UnknownKey { key, allowed } => {
            assert!(text.contains(key.as_str()), "{text}");
            assert!(!allowed.is_empty());
            if let Some(n) = named {
                assert_eq!(key, n, "the unknown key is the one set");
            }
            let (name, unknown) = key.split_once('.').unwrap_or((key.as_str(), ""));
            let known = section(name).unwrap_or_else(|| panic!("{key}: a known section"));
            assert!(
                !known.keys.iter().any(|k| k == unknown),
                "{key}: the key exists"
            );
            assert_eq!(
                allowed,
                &known.keys.join(", "),
                "the allowed keys are the section's"
            );
        }
        ConfigError::UnknownSection {
            section: section_name,
            allowed,
        } => {
            assert!(text.contains(section_name.as_str()), "{text}");
            assert!(allowed.contains("mesh"));
            assert!(section(section_name).is_none(), "{section_name} exists");
            if let Some(n) = named {
                assert_eq!(n.split_once('.').map_or(n, |(s, _)| s), section_name);
            }
        }
        ConfigError::Invalid { key, allowed, .. } => {
            assert!(text.contains(key.as_str()), "{text}");
            assert!(!allowed.is_empty());
            if let Some(n) = named {
                let section = n.split_once('.').map_or(n, |(s, _)| s);
                assert!(
                    key == n || key == section || related(n, key),
                    "the error names `{key}`, the key set was `{n}`: {text}"
                );
            }
        }
        ConfigError::MalformedOverride { text: t } => assert!(text.contains(t.as_str())),
        ConfigError::Parse { message, .. } => assert!(!message.is_empty(), "{text}"),
        ConfigError::Read { path, .. } => assert!(text.contains(path.as_str())),
        ConfigError::UnknownPreset { .. } => panic!("no preset is parsed here: {text}"),
    }
}

/// An accepted configuration passes its own checks, survives the file format, and builds into a
/// model or is refused as physically impossible.
pub fn check_config(c: &Config) {
    c.validate().expect("an accepted configuration validates");
    c.check_values()
        .expect("an accepted configuration is within every key's range");
    let text = c.to_toml_string();
    let back = Config::from_toml_str(&text)
        .unwrap_or_else(|e| panic!("an accepted configuration does not load back: {e}\n{text}"));
    assert_eq!(&back, c, "the file format round-trips");
    let _ = c.hash_hex();
    build_model(c);
}

/// `GearModel::new` on `c` (no panic: a model, or an error that names why). Its tables hold
/// 2 · steps_per_mesh · (teeth of both gears + harmonics) entries; above 50 000 the model is
/// built from a copy at 4 steps per mesh (the table length is the only difference) so a case
/// costs microseconds.
pub fn build_model(c: &Config) {
    let entries = 2
        * u64::from(c.sim.steps_per_mesh)
        * (u64::from(c.wheel.teeth) + u64::from(c.pinion.teeth) + u64::from(c.mesh.harmonics));
    let mut c = c.clone();
    if entries > 50_000 {
        c.sim.steps_per_mesh = 4;
    }
    match GearModel::new(&c) {
        Ok(m) => {
            let x = m.initial_state();
            let _ = m.observe(&x, &m.clock_at_step(0));
        }
        Err(e) => {
            assert!(
                matches!(e, ConfigError::Impossible(_)),
                "a checked configuration fails in the model with {e:?}"
            );
            assert!(!e.to_string().trim().is_empty());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Generators

/// Every `section.key` of the file format.
fn schema_keys() -> &'static [(&'static str, &'static str)] {
    static K: OnceLock<Vec<(&'static str, &'static str)>> = OnceLock::new();
    K.get_or_init(|| {
        sections()
            .iter()
            .flat_map(|s| s.keys.iter().map(move |k| (s.name.as_str(), k.as_str())))
            .collect()
    })
}

const UNKNOWN_SECTIONS: &[&str] = &["meshh", "gear", "Mesh", "sim2", "operating_point", "x"];
const UNKNOWN_KEYS: &[&str] = &["stifness", "teeth2", "mass", "k", "Teeth", "pinion_rpm"];

/// TOML value literals: wrong types, non-finite and huge numbers, odd syntax, nesting.
fn toml_literals() -> &'static [String] {
    static L: OnceLock<Vec<String>> = OnceLock::new();
    L.get_or_init(|| {
        let mut l: Vec<String> = [
            "-1",
            "0",
            "1",
            "2",
            "3",
            "4",
            "5",
            "25",
            "100",
            "999",
            "1000",
            "1001",
            "-0.0",
            "0.0",
            "1.0",
            "0.5",
            "0.999999",
            "0.9999995",
            "45.0",
            "45.000001",
            "10",
            "35",
            "360",
            "-360.5",
            "1e-300",
            "5e-324",
            "1.7976931348623157e308",
            "1e308",
            "1e309",
            "-1e309",
            "nan",
            "+nan",
            "-nan",
            "inf",
            "+inf",
            "-inf",
            "NaN",
            "Infinity",
            "9223372036854775807",
            "-9223372036854775808",
            "9223372036854775808",
            "4294967296",
            "65536",
            "65537",
            "10000000",
            "10000001",
            "0x7fffffff",
            "0o777",
            "0b101",
            "1_000",
            "1__0",
            "01",
            "+1",
            ".5",
            "1.",
            "1e",
            "\"auto\"",
            "\"fourier\"",
            "\"rectangular\"",
            "\"helical\"",
            "\"seed\"",
            "\"consistent\"",
            "\"none\"",
            "\"wheel\"",
            "\"pinion\"",
            "\"AUTO\"",
            "\"\"",
            "'auto'",
            "\"\\u0000\"",
            "\"\\uD800\"",
            "true",
            "false",
            "[]",
            "[1]",
            "[1,2,3]",
            "[1e8,2e8,3e8]",
            "[6e8, 9e8, 4.8e8, 1]",
            "[1.0, nan, 2.0]",
            "[0.5, -1, 1e400]",
            "[\"a\"]",
            "[[1]]",
            "[1, \"a\"]",
            "{}",
            "{a = 1}",
            "{ teeth = 25 }",
            "1979-05-27T07:32:00Z",
            "1979-05-27",
            "07:32:00",
            "\"\"\"multi\nline\"\"\"",
            "\"unterminated",
            "[1,",
            "= 1",
            "\n[mesh]\nharmonics = 1",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for depth in [10, 100, 1_000, 20_000] {
            l.push(format!("{}{}", "[".repeat(depth), "]".repeat(depth)));
            l.push("{a = ".repeat(depth) + "1" + &"}".repeat(depth));
        }
        l.push("[".repeat(100_000));
        l.push(format!("\"{}\"", "x".repeat(100_000)));
        l
    })
}

/// A value for `section.key`: near its default (scaled or shifted), a literal from the list, any
/// float or integer.
fn value_for(section: &'static str, key: &'static str) -> BoxedStrategy<String> {
    let default = Config::paper()
        .to_table()
        .ok()
        .and_then(|t| t.get(section)?.get(key).cloned());
    let literal = (0..toml_literals().len()).prop_map(|i| toml_literals()[i].clone());
    let any_float = any::<f64>().prop_map(|f| format!("{f:?}"));
    let any_int = any::<i64>().prop_map(|i| i.to_string());
    match default {
        Some(toml::Value::Float(f)) => prop_oneof![
            4 => prop_oneof![0.0..3.0f64, -1.0..0.0f64, Just(1e6), Just(1e-6)]
                .prop_map(move |x| toml::Value::Float(f * x).to_string()),
            3 => literal,
            1 => any_float,
            1 => any_int,
        ]
        .boxed(),
        Some(toml::Value::Integer(i)) => prop_oneof![
            4 => (-3i64..3, 0..3u32).prop_map(move |(d, shift)| (i.saturating_add(d) << shift).to_string()),
            3 => literal,
            1 => any_int,
            1 => any_float,
        ]
        .boxed(),
        Some(toml::Value::Array(a)) => {
            let n = a.len();
            prop_oneof![
                3 => prop::collection::vec(prop_oneof![0.0..1e9f64, -1.0..1.0f64, any::<f64>()], 0..(n + 3))
                    .prop_map(|v| format!("[{}]", v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "))),
                3 => literal,
            ]
            .boxed()
        }
        _ => literal.boxed(),
    }
}

/// A `(section, key)` to set: mostly the schema's, sometimes unknown.
fn name() -> impl Strategy<Value = (&'static str, &'static str)> {
    let keys = schema_keys();
    prop_oneof![
        12 => (0..keys.len()).prop_map(move |i| keys[i]),
        1 => ((0..UNKNOWN_SECTIONS.len()), (0..keys.len()))
            .prop_map(move |(s, k)| (UNKNOWN_SECTIONS[s], keys[k].1)),
        1 => ((0..sections().len()), (0..UNKNOWN_KEYS.len()))
            .prop_map(|(s, k)| (sections()[s].name.as_str(), UNKNOWN_KEYS[k])),
    ]
}

/// One `(section, key, value literal)`.
fn assignment() -> impl Strategy<Value = (&'static str, &'static str, String)> {
    name().prop_flat_map(|(s, k)| value_for(s, k).prop_map(move |v| (s, k, v)))
}

fn toml_doc(section: &str, key: &str, value: &str) -> String {
    format!("[\"{section}\"]\n\"{key}\" = {value}\n")
}

/// Line-level mutations of a TOML document.
#[derive(Debug, Clone)]
enum LineMut {
    Delete(usize),
    Duplicate(usize),
    Swap(usize, usize),
    /// Replace the value on a `key = value` line.
    SetValue(usize, String),
    /// Insert a `key = value` line or a section header.
    Insert(usize, String),
}

fn line_mut() -> impl Strategy<Value = LineMut> {
    let header = prop_oneof![
        (0..sections().len()).prop_map(|i| format!("[{}]", sections()[i].name)),
        (0..sections().len()).prop_map(|i| format!("[[{}]]", sections()[i].name)),
        (0..UNKNOWN_SECTIONS.len()).prop_map(|i| format!("[{}]", UNKNOWN_SECTIONS[i])),
        Just("[mesh.sub]".to_string()),
        Just("[]".to_string()),
        Just("mesh = 1".to_string()),
        Just("mesh.harmonics = 2".to_string()),
    ];
    let line = assignment().prop_map(|(_, k, v)| format!("{k} = {v}"));
    prop_oneof![
        2 => any::<usize>().prop_map(LineMut::Delete),
        2 => any::<usize>().prop_map(LineMut::Duplicate),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| LineMut::Swap(a, b)),
        5 => (any::<usize>(), assignment()).prop_map(|(i, (_, _, v))| LineMut::SetValue(i, v)),
        2 => (any::<usize>(), prop_oneof![3 => line, 1 => header]).prop_map(|(i, l)| LineMut::Insert(i, l)),
    ]
}

fn apply_lines(text: &str, muts: &[LineMut]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for m in muts {
        let n = lines.len();
        if n == 0 {
            break;
        }
        match m {
            LineMut::Delete(i) => {
                lines.remove(i % n);
            }
            LineMut::Duplicate(i) => {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
            LineMut::Swap(a, b) => lines.swap(a % n, b % n),
            LineMut::SetValue(i, v) => {
                let l = &mut lines[i % n];
                if let Some((k, _)) = l.split_once(" = ") {
                    *l = format!("{k} = {v}");
                }
            }
            LineMut::Insert(i, l) => lines.insert(i % (n + 1), l.clone()),
        }
    }
    lines.join("\n") + "\n"
}

fn paper_text() -> &'static str {
    static T: OnceLock<String> = OnceLock::new();
    T.get_or_init(|| Config::paper().to_toml_string())
}

fn config_dir() -> &'static std::path::Path {
    static D: OnceLock<std::path::PathBuf> = OnceLock::new();
    D.get_or_init(|| support::temp_dir("config"))
}

/// Loads `text` both ways (as a string, and as a file over the `paper` preset): the two agree,
/// and each answer passes the checks. `Config::load` over the `rated` preset is checked too.
pub fn load_both_ways(text: &[u8], named: Option<&str>) {
    let as_str = std::str::from_utf8(text).ok().map(Config::from_toml_str);
    if let Some(r) = &as_str {
        check_loaded(r, named);
    }
    let path = config_dir().join(format!(
        "{:?}-{:016x}.toml",
        std::thread::current().id(),
        support::fnv(text)
    ));
    std::fs::write(&path, text).expect("write the config file");
    let from_file = Config::load(Preset::Paper, Some(&path), &[]);
    check_loaded(&from_file, named);
    match &as_str {
        Some(r) => assert_eq!(
            r.as_ref().ok(),
            from_file.as_ref().ok(),
            "text and file load differently"
        ),
        None => assert!(
            matches!(from_file, Err(ConfigError::Read { .. })),
            "a file that is not UTF-8 is a read error"
        ),
    }
    let rated = Config::load(Preset::Rated, Some(&path), &[]);
    check_loaded(&rated, named);
    let _ = std::fs::remove_file(&path);
}

// ---------------------------------------------------------------------------------------------
// The properties

/// Arbitrary text and bytes as a configuration file.
#[test]
fn config_on_arbitrary_text() {
    let strategy = prop_oneof![
        "\\PC{0,300}".prop_map(String::into_bytes),
        "[\\[\\]a-z_\\.=\" \n0-9\\-+e,{}]{0,200}".prop_map(String::into_bytes),
        prop::collection::vec(any::<u8>(), 0..200),
    ];
    run("config.text", support::cases(), strategy, |bytes| {
        guard("config", "toml", &bytes, || load_both_ways(&bytes, None));
        tally("config.text", 1);
    });
}

/// The `paper` defaults as TOML with lines deleted, duplicated, swapped, re-valued and added,
/// then bytes damaged.
#[test]
fn config_on_mutated_defaults() {
    let strategy = (
        prop::collection::vec(line_mut(), 0..5),
        prop::collection::vec(byte_mut(), 0..3),
    );
    run(
        "config.mutated",
        support::cases(),
        strategy,
        |(lines, bytes): (Vec<LineMut>, Vec<ByteMut>)| {
            let mut text = apply_lines(paper_text(), &lines).into_bytes();
            apply_bytes(&mut text, &bytes);
            guard("config", "toml", &text, || load_both_ways(&text, None));
            tally("config.mutated", 1);
        },
    );
}

/// One key set to a value, as a file and as an override: an error names that key (or the key
/// a relation check names), and the two ways agree when the value is TOML.
#[test]
fn config_one_key() {
    run(
        "config.one_key",
        support::cases(),
        assignment(),
        |(section, key, value)| {
            let named = format!("{section}.{key}");
            let doc = toml_doc(section, key, &value);
            let assignment = format!("{section}.{key}={value}");
            let file = [doc.as_bytes(), b"# ", assignment.as_bytes()].concat();
            guard("config", "toml", &file, || {
                load_both_ways(doc.as_bytes(), Some(&named));
                let from_doc = Config::from_toml_str(&doc);
                let over = Config::paper().with_override(&assignment);
                check_loaded(&over, Some(&named));
                let loaded = Config::load(Preset::Paper, None, std::slice::from_ref(&assignment));
                check_loaded(&loaded, Some(&named));
                assert_eq!(over.as_ref().ok(), loaded.as_ref().ok());
                if let Ok(c) = &from_doc {
                    if !value.contains('\n') && !value.contains('#') {
                        assert_eq!(
                            over.as_ref().ok(),
                            Some(c),
                            "file and override agree on {assignment}"
                        );
                    }
                }
            });
            tally("config.one_key", 3);
        },
    );
}

/// Several overrides, well formed or not, over either preset.
#[test]
fn config_overrides() {
    let one = prop_oneof![
        6 => assignment().prop_map(|(s, k, v)| format!("{s}.{k}={v}")),
        1 => assignment().prop_map(|(s, k, v)| format!(" {s} . {k} = {v} ")),
        1 => "\\PC{0,40}",
        1 => "[a-z_]{0,10}(\\.[a-z_]{0,10})?(=[a-z0-9\\.\\[\\]]{0,10})?",
    ];
    let strategy = (prop::collection::vec(one, 0..6), any::<bool>());
    run(
        "config.overrides",
        support::cases(),
        strategy,
        |(overrides, rated)| {
            let file = overrides.join("\n").into_bytes();
            guard("config", "set", &file, || {
                let preset = if rated { Preset::Rated } else { Preset::Paper };
                let loaded = Config::load(preset, None, &overrides);
                check_loaded(&loaded, None);
                let base = preset.config();
                let all = base.with_overrides(&overrides);
                check_loaded(&all, None);
                assert_eq!(loaded.as_ref().ok(), all.as_ref().ok());
                let mut c = base;
                for o in &overrides {
                    let named = o
                        .split_once('=')
                        .map(|(p, _)| p.split('.').map(str::trim).collect::<Vec<_>>().join("."));
                    let r = c.with_override(o);
                    check_loaded(&r, named.as_deref().filter(|n| n.matches('.').count() == 1));
                    if let Ok(next) = r {
                        c = next;
                    }
                }
            });
            tally("config.overrides", 3 + overrides.len() as u64);
        },
    );
}
