//! Mutations shared by the text targets: byte-level damage and structure-aware edits of JSON
//! documents, with a dictionary of nasty literals.

use std::sync::OnceLock;

use proptest::prelude::*;
use serde_json::Value;

/// Literals that have broken parsers: non-finite and overflowing numbers, odd number syntax,
/// surrogates and control characters, empty and nested containers, wrong types.
pub fn dictionary() -> &'static [String] {
    static D: OnceLock<Vec<String>> = OnceLock::new();
    D.get_or_init(|| {
        let mut d: Vec<String> = [
            "NaN",
            "nan",
            "-nan",
            "Infinity",
            "-Infinity",
            "inf",
            "+inf",
            "1e999",
            "-1e999",
            "1e-999",
            "1E400",
            "-0",
            "-0.0",
            "0",
            "-1",
            "1",
            "0.5",
            "1e-300",
            "5e-324",
            "2.2250738585072014e-308",
            "1.7976931348623157e308",
            "1.7976931348623159e308",
            "4294967295",
            "4294967296",
            "9223372036854775807",
            "9223372036854775808",
            "-9223372036854775808",
            "-9223372036854775809",
            "18446744073709551615",
            "18446744073709551616",
            "123456789012345678901234567890",
            "01",
            "+1",
            ".5",
            "1.",
            "0x1F",
            "1_000",
            "1e",
            "--1",
            "null",
            "true",
            "false",
            "\"\"",
            "\"wt01\"",
            "\"wt02\"",
            "\"acc_pinion_x_mps2\"",
            "\"\\u0000\"",
            "\"\\ud800\"",
            "\"\\udc00\\ud800\"",
            "\"\u{1F600}\"",
            "\"\\\"",
            "\"a\nb\"",
            "[]",
            "{}",
            "[null]",
            "[1e999]",
            "[0,0,0]",
            "[-1]",
            "[18446744073709551615,0]",
            "[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]",
            "{\"a\":1}",
            "{\"pinion_rpm\":-1}",
            "{\"pinion_rpm\":null,\"pinion_torque_nm\":1e308}",
            ",",
            ":",
            "}",
            "]",
            "\"",
            "\\",
            "\u{0}",
            "\u{feff}",
            "\u{fffd}",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        d.push("9".repeat(400));
        d.push(format!("0.{}1", "0".repeat(400)));
        d.push(format!("1e{}", "9".repeat(30)));
        for depth in [127, 128, 129, 1000, 20_000] {
            d.push(format!("{}{}", "[".repeat(depth), "]".repeat(depth)));
            d.push("{\"a\":".repeat(depth) + "1" + &"}".repeat(depth));
        }
        d.push("[".repeat(50_000));
        d.push(format!("\"{}\"", "x".repeat(70_000)));
        d
    })
}

/// A dictionary entry by (any) index.
pub fn token(i: usize) -> &'static str {
    let d = dictionary();
    &d[i % d.len()]
}

/// One byte-level mutation; positions and lengths are taken modulo the input.
#[derive(Debug, Clone)]
pub enum ByteMut {
    /// XOR one byte with a non-zero mask.
    Flip { at: usize, mask: u8 },
    /// Keep only the first `at` bytes.
    Truncate { at: usize },
    /// Remove a span.
    Delete { at: usize, len: usize },
    /// Insert a dictionary token.
    Insert { at: usize, token: usize },
    /// Replace a span with a dictionary token.
    Replace { at: usize, len: usize, token: usize },
    /// Repeat a span in place.
    Duplicate { at: usize, len: usize },
    /// Wrap the whole input in `depth` arrays.
    Wrap { depth: usize },
}

/// Any [`ByteMut`].
pub fn byte_mut() -> impl Strategy<Value = ByteMut> {
    prop_oneof![
        4 => (any::<usize>(), 1..=255u8).prop_map(|(at, mask)| ByteMut::Flip { at, mask }),
        2 => any::<usize>().prop_map(|at| ByteMut::Truncate { at }),
        2 => (any::<usize>(), 1..64usize).prop_map(|(at, len)| ByteMut::Delete { at, len }),
        3 => (any::<usize>(), any::<usize>()).prop_map(|(at, token)| ByteMut::Insert { at, token }),
        3 => (any::<usize>(), 1..24usize, any::<usize>())
            .prop_map(|(at, len, token)| ByteMut::Replace { at, len, token }),
        1 => (any::<usize>(), 1..256usize).prop_map(|(at, len)| ByteMut::Duplicate { at, len }),
        1 => prop_oneof![1..200usize, Just(127), Just(128), Just(5_000)]
            .prop_map(|depth| ByteMut::Wrap { depth }),
    ]
}

/// Applies the mutations in order.
pub fn apply_bytes(bytes: &mut Vec<u8>, muts: &[ByteMut]) {
    for m in muts {
        let n = bytes.len();
        let pos = |at: usize| if n == 0 { 0 } else { at % (n + 1) };
        match *m {
            ByteMut::Flip { at, mask } => {
                if n > 0 {
                    bytes[at % n] ^= mask;
                }
            }
            ByteMut::Truncate { at } => bytes.truncate(pos(at)),
            ByteMut::Delete { at, len } => {
                let a = pos(at);
                let b = (a + len).min(n);
                bytes.drain(a..b);
            }
            ByteMut::Insert { at, token: t } => {
                let a = pos(at);
                bytes.splice(a..a, token(t).bytes());
            }
            ByteMut::Replace { at, len, token: t } => {
                let a = pos(at);
                let b = (a + len).min(n);
                bytes.splice(a..b, token(t).bytes());
            }
            ByteMut::Duplicate { at, len } => {
                let a = pos(at);
                let b = (a + len).min(n);
                let span = bytes[a..b].to_vec();
                bytes.splice(b..b, span);
            }
            ByteMut::Wrap { depth } => {
                let mut out = Vec::with_capacity(n + 2 * depth);
                out.extend(std::iter::repeat_n(b'[', depth));
                out.append(bytes);
                out.extend(std::iter::repeat_n(b']', depth));
                *bytes = out;
            }
        }
    }
}

/// One edit of a JSON document, aimed at its `obj`-th object (pre-order, modulo the number of
/// objects) and, where it names one, at that object's `key`-th key (modulo its keys).
#[derive(Debug, Clone)]
pub enum JsonEdit {
    /// Delete a field.
    Remove { obj: usize, key: usize },
    /// Write a field twice, the second time with its own value or a token.
    Duplicate {
        obj: usize,
        key: usize,
        token: Option<usize>,
    },
    /// Add an unknown (or known) field.
    Add {
        obj: usize,
        name: usize,
        token: usize,
    },
    /// Replace a field's value with a token (wrong types, non-finite and huge numbers, nesting).
    Set {
        obj: usize,
        key: usize,
        token: usize,
    },
    /// Replace the `elem`-th element of the array in that field with a token.
    SetElement {
        obj: usize,
        key: usize,
        elem: usize,
        token: usize,
    },
}

/// Field names an edit may add: every field of the messages and a few that exist nowhere.
pub const FIELD_NAMES: &[&str] = &[
    "schema_version",
    "asset",
    "sequence",
    "start_time_ns",
    "sample_rate_hz",
    "channels",
    "tach",
    "operating_point",
    "name",
    "unit",
    "samples",
    "pinion_pulse_times_ns",
    "wheel_pulse_times_ns",
    "pinion_rpm",
    "pinion_torque_nm",
    "location",
    "level",
    "user",
    "action",
    "shelve",
    "kind",
    "duration_s",
    "comment",
    "gain_db",
    "",
    "\u{0}",
    "__proto__",
];

/// Any [`JsonEdit`].
pub fn json_edit() -> impl Strategy<Value = JsonEdit> {
    let at = (0..8usize, 0..12usize);
    prop_oneof![
        2 => at.clone().prop_map(|(obj, key)| JsonEdit::Remove { obj, key }),
        2 => (at.clone(), proptest::option::of(any::<usize>()))
            .prop_map(|((obj, key), token)| JsonEdit::Duplicate { obj, key, token }),
        2 => (0..8usize, any::<usize>(), any::<usize>())
            .prop_map(|(obj, name, token)| JsonEdit::Add { obj, name, token }),
        4 => (at.clone(), any::<usize>()).prop_map(|((obj, key), token)| JsonEdit::Set { obj, key, token }),
        3 => (at, any::<usize>(), any::<usize>()).prop_map(|((obj, key), elem, token)| {
            JsonEdit::SetElement { obj, key, elem, token }
        }),
    ]
}

/// Writes `value` as JSON text with the edits applied (tokens are written raw, so the result
/// need not be JSON).
pub fn write_edited(value: &Value, edits: &[JsonEdit]) -> String {
    let objects = count_objects(value).max(1);
    let mut out = String::new();
    let mut next = 0;
    write_value(value, edits, objects, &mut next, &mut out);
    out
}

fn count_objects(v: &Value) -> usize {
    match v {
        Value::Object(m) => 1 + m.values().map(count_objects).sum::<usize>(),
        Value::Array(a) => a.iter().map(count_objects).sum(),
        _ => 0,
    }
}

fn write_value(v: &Value, edits: &[JsonEdit], objects: usize, next: &mut usize, out: &mut String) {
    match v {
        Value::Object(map) => {
            let me = *next;
            *next += 1;
            let keys: Vec<&String> = map.keys().collect();
            let aimed = |obj: usize| obj % objects == me;
            let key_of = |k: usize| (!keys.is_empty()).then(|| keys[k % keys.len()].as_str());
            out.push('{');
            let mut first = true;
            let mut sep = |out: &mut String| {
                if !first {
                    out.push(',');
                }
                first = false;
            };
            for (k, child) in map {
                let removed = edits.iter().any(|e| {
                    matches!(e, JsonEdit::Remove { obj, key } if aimed(*obj) && key_of(*key) == Some(k))
                });
                if removed {
                    continue;
                }
                let set = edits.iter().rev().find_map(|e| match e {
                    JsonEdit::Set { obj, key, token: t }
                        if aimed(*obj) && key_of(*key) == Some(k) =>
                    {
                        Some(token(*t))
                    }
                    _ => None,
                });
                sep(out);
                push_key(out, k);
                match set {
                    Some(t) => out.push_str(t),
                    None => match child {
                        Value::Array(items) => {
                            let element = edits.iter().rev().find_map(|e| match e {
                                JsonEdit::SetElement {
                                    obj,
                                    key,
                                    elem,
                                    token: t,
                                } if aimed(*obj)
                                    && key_of(*key) == Some(k)
                                    && !items.is_empty() =>
                                {
                                    Some((elem % items.len(), token(*t)))
                                }
                                _ => None,
                            });
                            out.push('[');
                            for (i, item) in items.iter().enumerate() {
                                if i > 0 {
                                    out.push(',');
                                }
                                match element {
                                    Some((j, t)) if j == i => out.push_str(t),
                                    _ => write_value(item, edits, objects, next, out),
                                }
                            }
                            out.push(']');
                        }
                        _ => write_value(child, edits, objects, next, out),
                    },
                }
                for e in edits {
                    if let JsonEdit::Duplicate { obj, key, token: t } = e {
                        if aimed(*obj) && key_of(*key) == Some(k) {
                            sep(out);
                            push_key(out, k);
                            match t {
                                Some(t) => out.push_str(token(*t)),
                                None => out.push_str(&child.to_string()),
                            }
                        }
                    }
                }
            }
            for e in edits {
                if let JsonEdit::Add {
                    obj,
                    name,
                    token: t,
                } = e
                {
                    if aimed(*obj) {
                        sep(out);
                        push_key(out, FIELD_NAMES[name % FIELD_NAMES.len()]);
                        out.push_str(token(*t));
                    }
                }
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_value(item, edits, objects, next, out);
            }
            out.push(']');
        }
        other => out.push_str(&other.to_string()),
    }
}

fn push_key(out: &mut String, k: &str) {
    out.push_str(&Value::String(k.to_string()).to_string());
    out.push(':');
}
