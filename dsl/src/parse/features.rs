//! `[features]` (permutation axes, optionally limited to some passes) and `[[exclude]]` rules.
use toml::de::DeValue;
use toml::Spanned;

use super::{is_identifier, pass_names, Cx, Entry, RESERVED_AXES};
use crate::material::*;

impl Cx {
    pub(super) fn features(&mut self, entry: Entry, material_passes: &[Pass]) -> Vec<Axis> {
        let Some(table) = self.table(entry, "features") else { return Vec::new() };
        if let Some((key, _)) = table.iter().nth(crate::limits::MAX_AXES) {
            self.error(
                key.span(),
                format!(
                    "the material declares {} axes, more than the {} a material may have",
                    table.len(),
                    crate::limits::MAX_AXES
                ),
            )
            .hint = Some("every axis multiplies the permutations; make some a parameter instead".into());
            return Vec::new();
        }
        let mut axes = Vec::new();
        for (key, value) in table.iter() {
            let name = key.get_ref().as_ref();
            if !is_identifier(name) {
                self.error(key.span(), format!("axis name `{name}` is not an identifier")).hint =
                    Some("use lower-case letters, digits and `_`, starting with a letter".into());
                continue;
            }
            if RESERVED_AXES.contains(&name) {
                self.error(key.span(), format!("`{name}` is reserved and cannot be an axis name")).hint =
                    Some(format!("reserved names: {}", RESERVED_AXES.join(", ")));
                continue;
            }
            // `axis = [values]`, or `axis = { values = [...], passes = [...] }` for an axis that
            // only some passes depend on.
            let (values_value, passes) = match value.get_ref() {
                DeValue::Table(t) => {
                    let mut values = None;
                    let mut passes = None;
                    let mut ok = true;
                    for (k, v) in t.iter() {
                        match k.get_ref().as_ref() {
                            "values" => values = Some(v),
                            "passes" => passes = Some(v),
                            other => {
                                self.unknown_key(k, other, &format!("in axis `{name}`"), &["values", "passes"]);
                                ok = false;
                            }
                        }
                    }
                    let Some(values) = values else {
                        if ok {
                            self.error(value.span(), format!("axis `{name}` has no `values`")).hint =
                                Some(format!("write `{name} = {{ values = [false, true], passes = [\"main\"] }}`"));
                        }
                        continue;
                    };
                    let passes = match passes {
                        None => None,
                        Some(p) => match self.axis_passes(p, name, material_passes) {
                            Some(p) => Some(p),
                            None => continue,
                        },
                    };
                    (values, passes)
                }
                _ => (value, None),
            };
            let DeValue::Array(items) = values_value.get_ref() else {
                self.error(
                    values_value.span(),
                    format!("axis `{name}` must be an array of values, found {}", values_value.get_ref().type_str()),
                )
                .hint = Some("write `[false, true]` for a switch or `[\"a\", \"b\"]` for a choice".into());
                continue;
            };
            if items.is_empty() {
                self.error(values_value.span(), format!("axis `{name}` has no values")).hint =
                    Some("an axis needs at least one value; remove it if it has none".into());
                continue;
            }
            if let Some(extra) = items.get(crate::limits::MAX_AXIS_VALUES) {
                self.error(
                    extra.span(),
                    format!(
                        "axis `{name}` has {} values, more than the {} an axis may have",
                        items.len(),
                        crate::limits::MAX_AXIS_VALUES
                    ),
                )
                .hint = Some("an axis value is a shader permutation; a value this fine-grained is a parameter".into());
                continue;
            }
            let mut values = Vec::new();
            let mut ok = true;
            let bools = matches!(items[0].get_ref(), DeValue::Boolean(_));
            for item in items.iter() {
                let v = match (item.get_ref(), bools) {
                    (DeValue::Boolean(b), true) => AxisValue::Bool(*b),
                    (DeValue::String(s), false) if is_identifier(s) => AxisValue::Enum(s.to_string()),
                    (DeValue::String(s), false) => {
                        self.error(item.span(), format!("axis value `{s}` is not an identifier")).hint =
                            Some("axis values become GLSL macros: letters, digits and `_`".into());
                        ok = false;
                        continue;
                    }
                    (other, _) => {
                        let expected = if bools { "a boolean" } else { "a string" };
                        self.error(
                            item.span(),
                            format!("axis `{name}` mixes value types: expected {expected}, found {}", other.type_str()),
                        );
                        ok = false;
                        continue;
                    }
                };
                if values.contains(&v) {
                    self.error(item.span(), format!("value `{}` appears twice in axis `{name}`", v.as_text()));
                    ok = false;
                } else {
                    values.push(v);
                }
            }
            if ok {
                axes.push(Axis { name: name.to_string(), values, passes, span: key.span().start..value.span().end });
            }
        }
        axes
    }

    pub(super) fn axis_passes(
        &mut self,
        value: &Spanned<DeValue>,
        axis: &str,
        material_passes: &[Pass],
    ) -> Option<Vec<Pass>> {
        let DeValue::Array(items) = value.get_ref() else {
            self.error(value.span(), format!("`passes` of axis `{axis}` must be an array of pass names"));
            return None;
        };
        let mut out = Vec::new();
        for item in items.iter() {
            let s = self.string(item, "passes[]")?;
            match Pass::parse(s).filter(|p| material_passes.contains(p)) {
                Some(p) if !out.contains(&p) => out.push(p),
                Some(_) => {
                    self.error(item.span(), format!("pass `{s}` is listed twice"));
                    return None;
                }
                None => {
                    self.error(
                        item.span(),
                        format!("axis `{axis}` names pass `{s}`, which the material does not have"),
                    )
                    .hint = Some(format!("the material's passes: {}", pass_names(material_passes)));
                    return None;
                }
            }
        }
        if out.is_empty() {
            self.error(value.span(), format!("axis `{axis}` applies to no pass")).hint =
                Some("list the passes whose shaders depend on it, or remove the axis".into());
            return None;
        }
        Some(out)
    }

    pub(super) fn exclusions(&mut self, entry: Entry, axes: &[Axis], passes: &[Pass]) -> Vec<Exclusion> {
        let DeValue::Array(items) = entry.1.get_ref() else {
            self.error(entry.1.span(), "`exclude` must be an array of tables").hint =
                Some("write each rule as [[exclude]] followed by `axis = value` lines".into());
            return Vec::new();
        };
        let mut out = Vec::new();
        for item in items.iter() {
            let DeValue::Table(rule) = item.get_ref() else {
                self.error(item.span(), "each exclusion must be a table");
                continue;
            };
            if rule.is_empty() {
                self.error(item.span(), "an empty exclusion would exclude every permutation").hint =
                    Some("name at least one axis (or `pass`) and the values to exclude".into());
                continue;
            }
            let mut rule_passes = None;
            let mut constraints = Vec::new();
            let mut ok = true;
            for (key, value) in rule.iter() {
                let name = key.get_ref().as_ref();
                let values: Vec<&Spanned<DeValue>> = match value.get_ref() {
                    DeValue::Array(a) => a.iter().collect(),
                    _ => vec![value],
                };
                if name == "pass" {
                    let mut ps = Vec::new();
                    for v in values {
                        let Some(s) = self.string(v, "exclude.pass") else {
                            ok = false;
                            continue;
                        };
                        match Pass::parse(s).filter(|p| passes.contains(p)) {
                            Some(p) => ps.push(p),
                            None => {
                                self.error(
                                    v.span(),
                                    format!("exclusion names pass `{s}`, which the material does not have"),
                                )
                                .hint = Some(format!("the material's passes: {}", pass_names(passes)));
                                ok = false;
                            }
                        }
                    }
                    rule_passes = Some(ps);
                    continue;
                }
                let Some((index, axis)) = axes.iter().enumerate().find(|(_, a)| a.name == name) else {
                    let known: Vec<&str> = axes.iter().map(|a| a.name.as_str()).chain(["pass"]).collect();
                    self.unknown_key(key, name, "in [[exclude]]", &known);
                    ok = false;
                    continue;
                };
                let mut matched = Vec::new();
                for v in values {
                    let parsed = match v.get_ref() {
                        DeValue::Boolean(b) => Some(AxisValue::Bool(*b)),
                        DeValue::String(s) => Some(AxisValue::Enum(s.to_string())),
                        _ => None,
                    };
                    match parsed.and_then(|p| axis.index_of(&p)) {
                        Some(i) => matched.push(i),
                        None => {
                            let shown = match v.get_ref() {
                                DeValue::String(s) => s.to_string(),
                                other => format!("{other:?}").chars().take(24).collect(),
                            };
                            let d = self.error(v.span(), format!("`{shown}` is not a value of axis `{name}`"));
                            d.label = Some("unknown axis value".into());
                            d.hint = Some(format!(
                                "axis `{name}` has: {}",
                                axis.values.iter().map(AxisValue::as_text).collect::<Vec<_>>().join(", ")
                            ));
                            ok = false;
                        }
                    }
                }
                matched.sort_unstable();
                matched.dedup();
                constraints.push((index, matched));
            }
            constraints.sort_by_key(|c| c.0);
            if let Some(ps) = &rule_passes {
                for (axis, _) in &constraints {
                    if let Some(p) = ps.iter().find(|p| !axes[*axis].applies_to(**p)) {
                        self.error(
                            item.span(),
                            format!(
                                "this exclusion names axis `{}`, which does not apply to pass `{}`",
                                axes[*axis].name,
                                p.name()
                            ),
                        )
                        .hint = Some(format!(
                            "pass `{}` has no permutations along `{}`: drop the axis from the rule",
                            p.name(),
                            axes[*axis].name
                        ));
                        ok = false;
                    }
                }
            }
            if ok {
                out.push(Exclusion { passes: rule_passes, constraints, span: item.span() });
            }
        }
        out
    }
}
