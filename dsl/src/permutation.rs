//! Permutation arithmetic and enumeration. The count of a material is computed from its axes
//! and exclusion rules before anything is enumerated (inclusion–exclusion over the rules), so a
//! material that would explode is rejected in microseconds, with the axes to blame.

use serde::Serialize;

use crate::diagnostic::Diagnostic;
use crate::key::PermutationKey;
use crate::material::{Axis, AxisValue, Exclusion, Material, Pass};

/// More rules than this in one pass and inclusion–exclusion would cost too much to run.
pub const MAX_EXCLUSIONS_PER_PASS: usize = 20;

/// One permutation: a material, a pass, and one value index per axis. Axes that do not apply
/// to the pass hold index 0 and take no part in the key, the defines or the manifest.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Permutation {
    pub pass: Pass,
    /// Index into each axis's values, in axis order.
    pub values: Vec<usize>,
}

impl Permutation {
    pub fn key(&self, material: &Material) -> PermutationKey {
        let live = self.live_axes(material);
        PermutationKey::new(&material.name, self.pass.name(), live.iter().map(|(a, v)| (*a, v.as_str())))
    }

    /// `(axis, value)` of the axes that apply to this permutation's pass, in axis order.
    pub fn live_axes<'m>(&self, material: &'m Material) -> Vec<(&'m str, String)> {
        material
            .axes
            .iter()
            .zip(&self.values)
            .filter(|(a, _)| a.applies_to(self.pass))
            .map(|(a, &i)| (a.name.as_str(), a.values[i].as_text()))
            .collect()
    }

    /// Whether axis `axis` applies to this permutation's pass.
    pub fn is_live(&self, material: &Material, axis: usize) -> bool {
        material.axes[axis].applies_to(self.pass)
    }

    pub fn value(&self, material: &Material, axis: usize) -> AxisValue {
        material.axes[axis].values[self.values[axis]].clone()
    }
}

/// The arithmetic of one material's permutations.
#[derive(Debug, Clone, Serialize)]
pub struct PermutationCount {
    pub total: u64,
    /// `(pass, permutations in that pass)`.
    pub per_pass: Vec<(String, u64)>,
    /// `(axis, number of values)`: the multiplier each axis contributes before exclusions.
    pub per_axis: Vec<(String, u64)>,
    /// Combinations removed by `[[exclude]]` rules.
    pub excluded: u64,
}

/// A rule applies to a pass when it names the pass (or no pass) and every axis it constrains
/// varies in that pass.
fn rule_applies(material: &Material, rule: &Exclusion, pass: Pass) -> bool {
    rule.passes.as_ref().is_none_or(|ps| ps.contains(&pass))
        && rule.constraints.iter().all(|(axis, _)| material.axes[*axis].applies_to(pass))
}

/// The number of values each axis has in a pass: 1 where it does not apply.
fn pass_sizes(material: &Material, pass: Pass) -> Vec<usize> {
    material.axes.iter().map(|a| if a.applies_to(pass) { a.values.len() } else { 1 }).collect()
}

/// Count without enumerating. Errors only when a pass has more rules than inclusion–exclusion
/// can afford.
pub fn count(material: &Material) -> Result<PermutationCount, Box<Diagnostic>> {
    let mut per_pass = Vec::new();
    let mut excluded_total = 0u64;
    for &pass in &material.passes {
        let sizes: Vec<u64> = pass_sizes(material, pass).into_iter().map(|s| s as u64).collect();
        let Some(full) = sizes.iter().try_fold(1u64, |acc, &s| acc.checked_mul(s)) else {
            return Err(Box::new(overflow(material, Some(pass))));
        };
        let rules: Vec<&Exclusion> = material.exclusions.iter().filter(|r| rule_applies(material, r, pass)).collect();
        if rules.len() > MAX_EXCLUSIONS_PER_PASS {
            return Err(Box::new(
                Diagnostic::at(&material.file, rules[MAX_EXCLUSIONS_PER_PASS].span.clone(), format!(
                    "pass `{}` of material `{}` has {} exclusion rules; at most {MAX_EXCLUSIONS_PER_PASS} are supported",
                    pass.name(), material.name, rules.len()
                ))
                .with_hint("merge rules by listing several values in one rule: `fog = [true, false]`"),
            ));
        }
        let excluded = union_size(&rules, &sizes);
        excluded_total += excluded;
        per_pass.push((pass.name().to_string(), full.saturating_sub(excluded)));
    }
    let Some(total) = per_pass.iter().try_fold(0u64, |acc, p| acc.checked_add(p.1)) else {
        return Err(Box::new(overflow(material, None)));
    };
    Ok(PermutationCount {
        total,
        per_pass,
        per_axis: material.axes.iter().map(|a| (a.name.clone(), a.values.len() as u64)).collect(),
        excluded: excluded_total,
    })
}

/// A material whose permutations do not fit in 64 bits: an error naming its axes, largest
/// first, rather than a count that saturates and a build that tries to enumerate it.
fn overflow(material: &Material, pass: Option<Pass>) -> Diagnostic {
    let mut axes: Vec<&Axis> = material.axes.iter().filter(|a| pass.is_none_or(|p| a.applies_to(p))).collect();
    axes.sort_by(|a, b| b.values.len().cmp(&a.values.len()).then(a.name.cmp(&b.name)));
    let factors: Vec<String> = axes.iter().take(6).map(|a| format!("{} ×{}", a.name, a.values.len())).collect();
    let bits: f64 = axes.iter().map(|a| (a.values.len() as f64).log2()).sum();
    let place = pass.map_or_else(|| "over its passes".to_owned(), |p| format!("in pass `{}`", p.name()));
    Diagnostic::at(
        &material.file,
        axes.first().map_or(material.passes_span.clone(), |a| a.span.clone()),
        format!(
            "material `{}` has more permutations {place} than 64 bits can count (about 2^{bits:.0}): {}{}",
            material.name,
            factors.join(" · "),
            if axes.len() > 6 { format!(" and {} more axes", axes.len() - 6) } else { String::new() }
        ),
    )
    .with_label("the axes multiply past 2^64")
    .with_hint("split the material, or exclude combinations with [[exclude]] rules")
}

/// Number of axis combinations matched by at least one rule, by inclusion–exclusion: the
/// intersection of a set of rules constrains each axis to the intersection of their value
/// sets, and matches the product of the constrained sizes.
fn union_size(rules: &[&Exclusion], sizes: &[u64]) -> u64 {
    let mut total: i128 = 0;
    for mask in 1u32..(1u32 << rules.len()) {
        let mut allowed: Vec<Option<Vec<usize>>> = vec![None; sizes.len()];
        let mut empty = false;
        for (i, rule) in rules.iter().enumerate() {
            if mask & (1 << i) == 0 {
                continue;
            }
            for (axis, vals) in &rule.constraints {
                let slot = &mut allowed[*axis];
                *slot = Some(match slot.take() {
                    None => vals.clone(),
                    Some(prev) => prev.into_iter().filter(|v| vals.contains(v)).collect(),
                });
                if slot.as_ref().is_some_and(Vec::is_empty) {
                    empty = true;
                }
            }
        }
        if empty {
            continue;
        }
        let size: i128 =
            allowed.iter().zip(sizes).map(|(a, &s)| a.as_ref().map_or(s as i128, |v| v.len() as i128)).product();
        if mask.count_ones() % 2 == 1 {
            total += size;
        } else {
            total -= size;
        }
    }
    total.max(0) as u64
}

/// Every permutation of a material, pass by pass, axes varying last-fastest. Call [`count`]
/// and check the budget first.
pub fn enumerate(material: &Material) -> Vec<Permutation> {
    let mut out = Vec::new();
    for &pass in &material.passes {
        let sizes = pass_sizes(material, pass);
        let rules: Vec<&Exclusion> = material.exclusions.iter().filter(|r| rule_applies(material, r, pass)).collect();
        let mut values = vec![0usize; sizes.len()];
        'combos: loop {
            let excluded = rules.iter().any(|r| r.constraints.iter().all(|(axis, vals)| vals.contains(&values[*axis])));
            if !excluded {
                out.push(Permutation { pass, values: values.clone() });
            }
            // Odometer increment, last axis fastest; done when the first axis wraps.
            let mut i = sizes.len();
            loop {
                if i == 0 {
                    break 'combos;
                }
                i -= 1;
                values[i] += 1;
                if values[i] < sizes[i] {
                    continue 'combos;
                }
                values[i] = 0;
            }
        }
    }
    out
}

/// The budget check of one material: over budget is an error at the `budget` key (or the
/// `[features]` axes) naming the axes that multiply the most.
pub fn check_budget(material: &Material, count: &PermutationCount) -> Result<(), Box<Diagnostic>> {
    if count.total <= material.budget {
        return Ok(());
    }
    let mut blame: Vec<&(String, u64)> = count.per_axis.iter().filter(|a| a.1 > 1).collect();
    blame.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let factors: Vec<String> = std::iter::once(format!("{} passes ×{}", material.passes.len(), material.passes.len()))
        .chain(blame.iter().map(|(n, k)| format!("{n} ×{k}")))
        .collect();
    let span = material
        .axes
        .iter()
        .find(|a| Some(&a.name) == blame.first().map(|b| &b.0))
        .map(|a| a.span.clone())
        .or(material.budget_span.clone())
        .unwrap_or(material.passes_span.clone());
    let worst = blame.first().map(|b| b.0.clone()).unwrap_or_else(|| "passes".into());
    Err(Box::new(
        Diagnostic::at(
            &material.file,
            span,
            format!(
                "material `{}` expands to {} permutations, over its budget of {}",
                material.name, count.total, material.budget
            ),
        )
        .with_label(format!("`{worst}` multiplies the count the most"))
        .with_hint(format!(
            "the count is {} ({} excluded); remove values, add [[exclude]] rules, or raise `budget` in [material]",
            factors.join(" · "),
            count.excluded
        )),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostic::SourceFile;
    use crate::parse::parse_material;
    use std::sync::Arc;

    fn material(text: &str) -> Material {
        let file = Arc::new(SourceFile::new("m.toml", "m.toml", text));
        parse_material(file, &[]).expect("valid material")
    }

    const BASE: &str = "[material]\ndomain = \"surface\"\npasses = [\"main\", \"depth\"]\n[fragment]\ncode = \"SurfaceOut surface(SurfaceIn s) { return surface_default(s); }\"\n";

    #[test]
    fn count_matches_enumeration_with_overlapping_rules() {
        let text = format!(
            "{BASE}[features]\na = [\"x\", \"y\", \"z\"]\nb = [false, true]\nc = [\"p\", \"q\"]\n\
             [[exclude]]\na = [\"x\", \"y\"]\nb = true\n[[exclude]]\na = \"y\"\nc = \"q\"\n[[exclude]]\npass = \"depth\"\nc = \"q\"\n"
        );
        let m = material(&text);
        let c = count(&m).unwrap();
        let e = enumerate(&m);
        assert_eq!(c.total as usize, e.len());
        // main: 12 - |{x,y}×true×{p,q}| (4) - |y×{f,t}×q| (2) + overlap y×true×q (1) = 7
        assert_eq!(c.per_pass[0].1, 7);
        // depth adds the c = q rule: 12 - |A ∪ B ∪ C| = 12 - (4 + 2 + 6 - 1 - 2 - 2 + 1) = 4
        assert_eq!(c.per_pass[1].1, 4);
    }

    #[test]
    fn axes_that_skip_a_pass_do_not_multiply_it() {
        let text = format!(
            "{BASE}[features]\na = {{ values = [\"x\", \"y\", \"z\"], passes = [\"main\"] }}\nb = [false, true]\n\
             [[exclude]]\na = \"x\"\nb = true\n"
        );
        let m = material(&text);
        let c = count(&m).unwrap();
        // main: 3 × 2 − 1 excluded; depth: only b varies, and the rule names `a`, so it skips depth.
        assert_eq!(c.per_pass, vec![("main".to_string(), 5), ("depth".to_string(), 2)]);
        let e = enumerate(&m);
        assert_eq!(e.len(), 7);
        let depth_keys: std::collections::HashSet<_> =
            e.iter().filter(|p| p.pass == Pass::Depth).map(|p| p.key(&m)).collect();
        assert_eq!(depth_keys.len(), 2);
        let depth = e.iter().find(|p| p.pass == Pass::Depth).unwrap();
        assert_eq!(depth.live_axes(&m), vec![("b", "false".to_string())]);
    }

    #[test]
    fn no_axes_means_one_permutation_per_pass() {
        let m = material(BASE);
        assert_eq!(count(&m).unwrap().total, 2);
        assert_eq!(enumerate(&m).len(), 2);
    }

    #[test]
    fn keys_are_unique_within_a_material() {
        let m = material(&format!("{BASE}[features]\na = [\"x\", \"y\", \"z\"]\nb = [false, true]\n"));
        let keys: std::collections::HashSet<_> = enumerate(&m).iter().map(|p| p.key(&m)).collect();
        assert_eq!(keys.len(), 12);
    }
}
