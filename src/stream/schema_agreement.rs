//! The hand-written JSON Schemas of `schemas/` against the Rust message types, field by field.
//!
//! Why this way (see also `schemas/README.md`): the committed schemas are written by hand because
//! their titles and descriptions are what a Foxglove user reads (units, meanings, when a field is
//! absent), and generated text would be the Rust doc comments, written for programmers. So the
//! schemas stay the documents, and this test makes the Rust types the judge of their *shape*: in
//! unit tests only, the message types derive `schemars::JsonSchema` (a dev-dependency; the library
//! never links it), a schema is generated for what each type *serialises* (schemars' serialize
//! contract reads the serde attributes: `rename_all`, `skip_serializing_if`, `flatten`, `tag`),
//! and both schemas are reduced to the same [`Shape`]: at every level the JSON types, the enum
//! words, the property names and the required list, array items and fixed-length tuples.
//! Descriptions, titles, bounds (`minimum`, `pattern`, …) and conditions (`if`/`then`) are the
//! hand-written schema's own and not compared.
//!
//! A field added to a type and not to its schema (or the reverse), a renamed field, a wrong
//! type, a wrong required-ness or a wrong enum word is a difference, and every difference is
//! reported with the schema file and its JSON path, all at once.
//!
//! Two reductions keep the comparison about the wire: a property the type may leave out
//! (`skip_serializing_if = "Option::is_none"`) is never written as `null`, so the generated
//! `null` is dropped from it; and a committed `const`/`enum` on a plain Rust type (the
//! `schema_version` 1, the `geartwin.diagnosis/1` tag, Foxglove's level numbers) is a narrowing
//! the schema may make, accepted when every listed value has the Rust type's JSON type.

use std::collections::{BTreeMap, BTreeSet};

use schemars::generate::SchemaSettings;
use schemars::JsonSchema;
use serde_json::Value;

use crate::alarm::{AlarmCommand, AlarmEvent};
use crate::stream::messages::{
    AssetState, AssetView, DiagnosisMessage, NodeStatus, OwnershipChange, TwinState, VibrationFrame,
};
use crate::stream::schemas::{self, SchemaDef};

/// What a schema says about the shape of a JSON value, with documentation and bounds left out.
#[derive(Debug, Clone, Default, PartialEq)]
struct Shape {
    /// No constraint on the type (a `serde_json::Value` field, or `{}` in the schema).
    any: bool,
    /// JSON types: `null`, `boolean`, `integer`, `number`, `string`, `array`, `object`.
    types: BTreeSet<String>,
    /// The allowed values (`enum`, `const`), as JSON text; `None`: any value of the types.
    values: Option<BTreeSet<String>>,
    /// Properties of an object.
    props: BTreeMap<String, Shape>,
    /// Required properties of an object.
    required: BTreeSet<String>,
    /// Items of an array of any length.
    items: Option<Box<Shape>>,
    /// Items of a fixed-length array, by position.
    tuple: Option<Vec<Shape>>,
}

/// `values` and `null`.
fn with_null(values: &BTreeSet<String>) -> BTreeSet<String> {
    let mut v = values.clone();
    v.insert("null".into());
    v
}

/// The JSON type of a value (`integer` for whole numbers).
fn type_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(n) if n.is_i64() || n.is_u64() => "integer",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    }
}

impl Shape {
    fn any() -> Self {
        Shape {
            any: true,
            ..Shape::default()
        }
    }

    /// `number` includes `integer`.
    fn tidy(mut self) -> Self {
        if self.types.contains("number") {
            self.types.remove("integer");
        }
        self
    }

    /// Either shape (`anyOf`, `oneOf`): types, values and properties joined; required only
    /// what both require.
    fn union(self, other: Shape) -> Shape {
        if self.any || other.any {
            return Shape::any();
        }
        // A null alternative adds `null` to the types without opening the enum.
        let only_null = |s: &Shape| s.values.is_none() && s.types.iter().all(|t| t == "null");
        let values = match (&self.values, &other.values) {
            (Some(a), Some(b)) => Some(a.union(b).cloned().collect()),
            (Some(a), None) if only_null(&other) => Some(with_null(a)),
            (None, Some(b)) if only_null(&self) => Some(with_null(b)),
            _ => None,
        };
        let mut props = self.props;
        for (k, v) in other.props {
            let merged = match props.remove(&k) {
                Some(p) => p.union(v),
                None => v,
            };
            props.insert(k, merged);
        }
        let required = if !self.types.contains("object") {
            other.required
        } else if !other.types.contains("object") {
            self.required
        } else {
            self.required
                .intersection(&other.required)
                .cloned()
                .collect()
        };
        Shape {
            any: false,
            types: self.types.union(&other.types).cloned().collect(),
            values,
            props,
            required,
            items: match (self.items, other.items) {
                (Some(a), Some(b)) => Some(Box::new(a.union(*b))),
                (a, b) => a.or(b),
            },
            tuple: self.tuple.or(other.tuple),
        }
        .tidy()
    }

    /// Both shapes (`allOf`, or a schema's own keywords with its `anyOf`): types met, properties
    /// joined, required what either requires.
    fn intersect(self, other: Shape) -> Shape {
        let types = if self.any {
            other.types.clone()
        } else if other.any {
            self.types.clone()
        } else {
            let mut t: BTreeSet<String> = self.types.intersection(&other.types).cloned().collect();
            // integer ∧ number = integer.
            for (a, b) in [(&self.types, &other.types), (&other.types, &self.types)] {
                if a.contains("integer") && b.contains("number") {
                    t.insert("integer".into());
                }
            }
            t
        };
        let mut props = self.props;
        for (k, v) in other.props {
            let merged = match props.remove(&k) {
                Some(p) => p.intersect(v),
                None => v,
            };
            props.insert(k, merged);
        }
        Shape {
            any: self.any && other.any,
            types,
            values: match (self.values, other.values) {
                (Some(a), Some(b)) => Some(a.intersection(&b).cloned().collect()),
                (a, b) => a.or(b),
            },
            props,
            required: self.required.union(&other.required).cloned().collect(),
            items: match (self.items, other.items) {
                (Some(a), Some(b)) => Some(Box::new(a.intersect(*b))),
                (a, b) => a.or(b),
            },
            tuple: self.tuple.or(other.tuple),
        }
    }
}

/// Reduces `schema` (inside the document `root`, for `$ref`s) to its [`Shape`].
fn shape(schema: &Value, root: &Value) -> Shape {
    let map = match schema {
        Value::Bool(true) => return Shape::any(),
        Value::Object(m) => m,
        other => panic!("not a schema: {other}"),
    };
    let mut own = Shape::default();
    let mut constrained = false;
    if let Some(t) = map.get("type") {
        constrained = true;
        match t {
            Value::String(s) => {
                own.types.insert(s.clone());
            }
            Value::Array(list) => own
                .types
                .extend(list.iter().filter_map(|t| t.as_str().map(String::from))),
            _ => panic!("odd type {t}"),
        }
    }
    let values: Option<Vec<&Value>> = match (map.get("const"), map.get("enum")) {
        (Some(c), _) => Some(vec![c]),
        (None, Some(Value::Array(e))) => Some(e.iter().collect()),
        _ => None,
    };
    if let Some(values) = values {
        if !constrained {
            own.types = values.iter().map(|v| type_of(v).to_string()).collect();
            constrained = true;
        }
        own.values = Some(values.iter().map(|v| v.to_string()).collect());
    }
    if let Some(Value::Object(props)) = map.get("properties") {
        if !constrained {
            own.types.insert("object".into());
            constrained = true;
        }
        for (k, p) in props {
            own.props.insert(k.clone(), shape(p, root));
        }
    }
    if let Some(Value::Array(req)) = map.get("required") {
        own.required = req
            .iter()
            .filter_map(|r| r.as_str().map(String::from))
            .collect();
    }
    let len = |k: &str| map.get(k).and_then(Value::as_u64);
    if let Some(Value::Array(prefix)) = map.get("prefixItems") {
        own.tuple = Some(prefix.iter().map(|p| shape(p, root)).collect());
    } else if let Some(items) = map.get("items").filter(|i| i.is_object()) {
        let item = shape(items, root);
        match (len("minItems"), len("maxItems")) {
            // [T; N]: a tuple of N alike.
            (Some(n), Some(m)) if n == m => own.tuple = Some(vec![item; n as usize]),
            _ => own.items = Some(Box::new(item)),
        }
    }
    let mut result = if constrained {
        own.tidy()
    } else {
        Shape { any: true, ..own }
    };
    if let Some(Value::String(r)) = map.get("$ref") {
        let target = r
            .strip_prefix('#')
            .and_then(|p| root.pointer(p))
            .unwrap_or_else(|| panic!("unresolved $ref {r}"));
        result = result.intersect(shape(target, root));
    }
    for key in ["anyOf", "oneOf"] {
        if let Some(Value::Array(alts)) = map.get(key) {
            let joined = alts
                .iter()
                .map(|a| shape(a, root))
                .reduce(Shape::union)
                .expect("an alternative");
            result = result.intersect(joined);
        }
    }
    if let Some(Value::Array(all)) = map.get("allOf") {
        for a in all {
            result = result.intersect(shape(a, root));
        }
    }
    result
}

/// A property the type may leave out is never written as `null`: drop the generated `null`.
fn without_null_of_optional(mut s: Shape) -> Shape {
    let required = s.required.clone();
    for (k, p) in std::mem::take(&mut s.props) {
        let mut p = without_null_of_optional(p);
        if !required.contains(&k) && p.types.len() > 1 {
            p.types.remove("null");
            if let Some(v) = p.values.as_mut() {
                v.remove("null");
            }
        }
        s.props.insert(k, p);
    }
    s.items = s.items.map(|i| Box::new(without_null_of_optional(*i)));
    s.tuple = s
        .tuple
        .map(|t| t.into_iter().map(without_null_of_optional).collect());
    s
}

fn list<'a>(set: impl IntoIterator<Item = &'a String>) -> String {
    set.into_iter().cloned().collect::<Vec<_>>().join(", ")
}

/// Every difference between the committed shape and the generated one, with its JSON path.
fn compare(path: &str, committed: &Shape, generated: &Shape, out: &mut Vec<String>) {
    let at = if path.is_empty() { "/" } else { path };
    if committed.any != generated.any {
        out.push(format!(
            "{at}: schema {} but Rust {}",
            if committed.any {
                "allows any value"
            } else {
                "constrains the type"
            },
            if generated.any {
                "writes any value"
            } else {
                "writes typed values"
            }
        ));
        return;
    }
    if committed.types != generated.types {
        out.push(format!(
            "{at}: type [{}] in the schema, [{}] in Rust",
            list(&committed.types),
            list(&generated.types)
        ));
    }
    match (&committed.values, &generated.values) {
        (Some(c), Some(g)) if c != g => out.push(format!(
            "{at}: values [{}] in the schema, [{}] in Rust",
            list(c),
            list(g)
        )),
        (None, Some(g)) => out.push(format!(
            "{at}: the schema allows any {}, Rust writes only [{}]",
            list(&committed.types),
            list(g)
        )),
        (Some(c), None) => {
            // A narrowing of a plain Rust type: each value must be of that type.
            for v in c {
                let t = type_of(&serde_json::from_str(v).expect("JSON text"));
                let fits = generated.types.contains(t)
                    || (t == "integer" && generated.types.contains("number"));
                if !fits {
                    out.push(format!(
                        "{at}: the schema's value {v} is not a Rust {}",
                        list(&generated.types)
                    ));
                }
            }
        }
        _ => {}
    }
    if committed.types.contains("object") || generated.types.contains("object") {
        for k in committed.props.keys() {
            if !generated.props.contains_key(k) {
                out.push(format!("{path}/{k}: in the schema, not in the Rust type"));
            }
        }
        for k in generated.props.keys() {
            if !committed.props.contains_key(k) {
                out.push(format!("{path}/{k}: in the Rust type, not in the schema"));
            }
        }
        for k in committed.required.difference(&generated.required) {
            out.push(format!(
                "{path}/{k}: required by the schema, optional in Rust"
            ));
        }
        for k in generated.required.difference(&committed.required) {
            out.push(format!(
                "{path}/{k}: always written by Rust, optional in the schema"
            ));
        }
        for (k, c) in &committed.props {
            if let Some(g) = generated.props.get(k) {
                compare(&format!("{path}/{k}"), c, g, out);
            }
        }
    }
    match (&committed.items, &generated.items) {
        (Some(c), Some(g)) => compare(&format!("{path}/[]"), c, g, out),
        (None, None) => {}
        _ => {
            if committed.types.contains("array") || generated.types.contains("array") {
                out.push(format!(
                    "{at}: items of any length in one, not in the other"
                ));
            }
        }
    }
    match (&committed.tuple, &generated.tuple) {
        (Some(c), Some(g)) if c.len() == g.len() => {
            for (i, (c, g)) in c.iter().zip(g).enumerate() {
                compare(&format!("{path}/{i}"), c, g, out);
            }
        }
        (None, None) => {}
        (c, g) => out.push(format!(
            "{at}: a tuple of {:?} items in the schema, {:?} in Rust",
            c.as_ref().map(Vec::len),
            g.as_ref().map(Vec::len)
        )),
    }
}

/// The schema schemars derives for what `T` serialises.
fn generated<T: JsonSchema>() -> Value {
    SchemaSettings::draft2020_12()
        .for_serialize()
        .into_generator()
        .into_root_schema_for::<T>()
        .to_value()
}

/// The differences between a committed schema and the one generated for `T`.
fn differences<T: JsonSchema>(def: SchemaDef) -> Vec<String> {
    let committed: Value = serde_json::from_str(def.json).expect("schema JSON");
    let gen = generated::<T>();
    let (c, g) = (shape(&committed, &committed), shape(&gen, &gen));
    let mut out = Vec::new();
    compare(
        "",
        &without_null_of_optional(c),
        &without_null_of_optional(g),
        &mut out,
    );
    out.into_iter()
        .map(|d| format!("schemas/{}.json {d}", def.name))
        .collect()
}

#[test]
fn committed_schemas_agree_with_the_rust_types() {
    let mut all = Vec::new();
    all.extend(differences::<VibrationFrame>(schemas::VIBRATION_FRAME));
    all.extend(differences::<TwinState>(schemas::TWIN_STATE));
    all.extend(differences::<DiagnosisMessage>(schemas::DIAGNOSIS));
    all.extend(differences::<AlarmEvent>(schemas::ALARM_EVENT));
    all.extend(differences::<AlarmCommand>(schemas::ALARM_COMMAND));
    all.extend(differences::<NodeStatus>(schemas::NODE_STATUS));
    all.extend(differences::<AssetState>(schemas::ASSET_STATE));
    all.extend(differences::<AssetView>(schemas::ASSET_VIEW));
    all.extend(differences::<OwnershipChange>(schemas::OWNERSHIP_CHANGE));
    all.extend(differences::<
        crate::diagnostics::commissioning::CommissionStatus,
    >(schemas::COMMISSION_STATUS));
    all.extend(differences::<
        crate::diagnostics::commissioning::CommissionCommand,
    >(schemas::COMMISSION_COMMAND));
    // Foxglove's published schema requires nothing (none of its generated schemas do) and is
    // not ours to edit: that we always write every field is fine; names, types and values
    // must still agree.
    all.extend(
        differences::<crate::record::foxglove::Log<'static>>(schemas::FOXGLOVE_LOG)
            .into_iter()
            .filter(|d| !d.ends_with("always written by Rust, optional in the schema")),
    );
    assert!(
        all.is_empty(),
        "the schemas and the Rust types disagree:\n{}",
        all.join("\n")
    );
}
