//! `[params]`: typed material parameters with defaults and ranges.
use std::ops::Range;

use toml::de::DeValue;
use toml::Spanned;

use super::{closest, is_identifier, Cx, Entry, GLSL_RESERVED};
use crate::material::*;

impl Cx {
    pub(super) fn params(&mut self, entry: Entry) -> Vec<Param> {
        let Some(table) = self.table(entry, "params") else { return Vec::new() };
        if let Some((key, _)) = table.iter().nth(crate::limits::MAX_MATERIAL_PARAMS) {
            self.error(
                key.span(),
                format!(
                    "the material declares {} parameters, more than the {} a material may have",
                    table.len(),
                    crate::limits::MAX_MATERIAL_PARAMS
                ),
            )
            .hint = Some("group values into vectors or textures, or split the material".into());
            return Vec::new();
        }
        let mut out = Vec::new();
        for (key, value) in table.iter() {
            let name = key.get_ref().as_ref();
            if !is_identifier(name) || name.starts_with("dp_") {
                self.error(key.span(), format!("parameter name `{name}` is not allowed")).hint =
                    Some("use an identifier of lower-case letters, digits and `_` not starting with `dp_`".into());
                continue;
            }
            if GLSL_RESERVED.contains(&name) {
                self.error(key.span(), format!("parameter name `{name}` is a GLSL keyword"));
                continue;
            }
            if let Some(p) = self.param(name, key.span(), value) {
                out.push(p);
            }
        }
        out
    }

    pub(super) fn param(&mut self, name: &str, key_span: Range<usize>, value: &Spanned<DeValue>) -> Option<Param> {
        let DeValue::Table(t) = value.get_ref() else {
            self.error(
                value.span(),
                format!("parameter `{name}` must be a table, found {}", value.get_ref().type_str()),
            )
            .hint = Some(format!("write `{name} = {{ type = \"float\", default = 0.5 }}`"));
            return None;
        };
        let span = key_span.start..value.span().end;
        let mut ty_value = None;
        let mut default = None;
        let mut range = None;
        let mut doc = None;
        let mut format = None;
        let mut element = None;
        for (k, v) in t.iter() {
            match k.get_ref().as_ref() {
                "type" => ty_value = Some(v),
                "default" => default = Some(v),
                "range" => range = Some(v),
                "doc" => doc = self.string(v, "doc").map(str::to_string),
                "format" => format = Some(v),
                "element" => element = Some(v),
                other => self.unknown_key(
                    k,
                    other,
                    &format!("in parameter `{name}`"),
                    &["type", "default", "range", "doc", "format", "element"],
                ),
            }
        }
        let Some(ty_value) = ty_value else {
            self.error(span, format!("parameter `{name}` has no `type`")).hint =
                Some(format!("types: {}", ParamType::NAMES.join(", ")));
            return None;
        };
        let ty_name = self.string(ty_value, "type")?;
        let ty = match ty_name {
            "float" => ParamType::Float,
            "int" => ParamType::Int,
            "bool" => ParamType::Bool,
            "vec2" => ParamType::Vec2,
            "vec3" => ParamType::Vec3,
            "vec4" => ParamType::Vec4,
            "color" => ParamType::Color,
            "angle" => ParamType::Angle,
            "texture2d" => ParamType::Texture2d,
            "texture_cube" => ParamType::TextureCube,
            "image2d" => {
                let Some(f) = format else {
                    self.error(span, format!("image2d parameter `{name}` needs a `format`")).hint =
                        Some(format!("formats: {}", ImageFormat::ALL.map(|f| f.name()).join(", ")));
                    return None;
                };
                let fs = self.string(f, "format")?;
                match ImageFormat::parse(fs) {
                    Some(format) => ParamType::Image2d { format },
                    None => {
                        self.error(f.span(), format!("unknown image format `{fs}`")).hint =
                            Some(format!("formats: {}", ImageFormat::ALL.map(|f| f.name()).join(", ")));
                        return None;
                    }
                }
            }
            "buffer" => {
                let Some(e) = element else {
                    self.error(span, format!("buffer parameter `{name}` needs an `element`")).hint = Some(
                        "name the struct of an include module each element is, e.g. `element = \"Particle\"`".into(),
                    );
                    return None;
                };
                let es = self.string(e, "element")?;
                let glsl_name = es.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                    && es.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
                if !glsl_name {
                    self.error(e.span(), format!("`{es}` is not a struct name"));
                    return None;
                }
                ParamType::Buffer { element: es.to_string() }
            }
            other => {
                let d = self.error(ty_value.span(), format!("unknown parameter type `{other}`"));
                d.hint = Some(match closest(other, &ParamType::NAMES) {
                    Some(best) => format!("did you mean `{best}`? types: {}", ParamType::NAMES.join(", ")),
                    None => format!("types: {}", ParamType::NAMES.join(", ")),
                });
                return None;
            }
        };
        if format.is_some() && !matches!(ty, ParamType::Image2d { .. }) {
            self.error(format.map(|f| f.span()).unwrap_or(span.clone()), "`format` is only for image2d parameters");
            return None;
        }
        if element.is_some() && !matches!(ty, ParamType::Buffer { .. }) {
            self.error(element.map(|f| f.span()).unwrap_or(span.clone()), "`element` is only for buffer parameters");
            return None;
        }

        let range = match range {
            None => None,
            Some(r) => {
                if ty.components() != Some(1) || ty == ParamType::Bool {
                    self.error(
                        r.span(),
                        format!("a `range` is only for float, int and angle parameters, not {}", ty.name()),
                    );
                    return None;
                }
                let nums = self.numbers(r, "range")?;
                if nums.len() != 2 || nums[0] > nums[1] {
                    self.error(r.span(), "`range` must be `[min, max]` with min <= max");
                    return None;
                }
                Some((nums[0], nums[1]))
            }
        };

        let default = match (&ty, default) {
            (ParamType::Image2d { .. }, Some(d)) => {
                self.error(d.span(), "an image2d parameter has no default: the runtime binds it");
                return None;
            }
            (ParamType::Image2d { .. }, None) => ParamValue::None,
            (ParamType::Buffer { .. }, Some(d)) => {
                self.error(d.span(), "a buffer parameter has no default: the effect's pass binds it");
                return None;
            }
            (ParamType::Buffer { .. }, None) => ParamValue::None,
            (ParamType::Texture2d | ParamType::TextureCube, d) => {
                let Some(d) = d else {
                    return Some(Param {
                        name: name.into(),
                        ty,
                        default: ParamValue::Texture("black".into()),
                        range,
                        doc,
                        span,
                    });
                };
                let s = self.string(d, "default")?;
                if s.is_empty() || s.contains("..") || s.starts_with('/') || s.contains('\\') {
                    self.error(
                        d.span(),
                        format!("texture `{s}` must be a built-in or a relative path inside the textures folder"),
                    )
                    .hint = Some("built-ins: black, white, gray, flat_normal".into());
                    return None;
                }
                ParamValue::Texture(s.to_string())
            }
            (_, None) => {
                self.error(span, format!("parameter `{name}` has no `default`"));
                return None;
            }
            (ParamType::Bool, Some(d)) => match d.get_ref() {
                DeValue::Boolean(b) => ParamValue::Scalars(vec![if *b { 1.0 } else { 0.0 }]),
                other => {
                    self.error(
                        d.span(),
                        format!("parameter `{name}` is a bool, but its default is {}", other.type_str()),
                    );
                    return None;
                }
            },
            (ParamType::Int, Some(d)) => match d.get_ref() {
                DeValue::Integer(i) => match i.as_str().replace('_', "").parse::<i32>() {
                    Ok(v) => ParamValue::Scalars(vec![v as f64]),
                    Err(_) => {
                        self.error(d.span(), format!("default of `{name}` does not fit a 32-bit int"));
                        return None;
                    }
                },
                other => {
                    self.error(
                        d.span(),
                        format!("parameter `{name}` is an int, but its default is {}", other.type_str()),
                    );
                    return None;
                }
            },
            (_, Some(d)) => {
                let n = ty.components().unwrap_or(1);
                let scalar = n == 1;
                let nums = if scalar {
                    match self.number(d) {
                        Some(x) => vec![x],
                        None => {
                            self.error(
                                d.span(),
                                format!(
                                    "parameter `{name}` is a {}, but its default is {}",
                                    ty.name(),
                                    d.get_ref().type_str()
                                ),
                            )
                            .label = Some("expected a number".into());
                            return None;
                        }
                    }
                } else {
                    self.numbers(d, "default")?
                };
                let want_ok = match ty {
                    ParamType::Color => nums.len() == 3 || nums.len() == 4,
                    _ => nums.len() == n,
                };
                if !want_ok {
                    let want = if ty == ParamType::Color { "3 or 4".to_string() } else { n.to_string() };
                    self.error(
                        d.span(),
                        format!("default of {} `{name}` needs {want} components, found {}", ty.name(), nums.len()),
                    );
                    return None;
                }
                let mut nums = nums;
                if ty == ParamType::Color && nums.len() == 3 {
                    nums.push(1.0);
                }
                ParamValue::Scalars(nums)
            }
        };
        if let (Some((lo, hi)), ParamValue::Scalars(v)) = (range, &default) {
            let x = v[0];
            if x < lo || x > hi {
                let d = self.error(span.clone(), format!("default {x} of `{name}` is outside its range [{lo}, {hi}]"));
                d.label = Some("out of range".into());
                d.hint = Some("change the default or widen the range".into());
                return None;
            }
        }
        if let ParamValue::Scalars(v) = &default {
            if v.iter().any(|x| !x.is_finite()) {
                self.error(span, format!("default of `{name}` is not a finite number"));
                return None;
            }
        }
        Some(Param { name: name.into(), ty, default, range, doc, span })
    }

    pub(super) fn number(&mut self, v: &Spanned<DeValue>) -> Option<f64> {
        match v.get_ref() {
            DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
            DeValue::Integer(i) => i.as_str().replace('_', "").parse::<i64>().ok().map(|x| x as f64),
            _ => None,
        }
    }

    pub(super) fn numbers(&mut self, v: &Spanned<DeValue>, what: &str) -> Option<Vec<f64>> {
        let DeValue::Array(items) = v.get_ref() else {
            self.error(v.span(), format!("`{what}` must be an array of numbers, found {}", v.get_ref().type_str()));
            return None;
        };
        let mut out = Vec::new();
        for item in items.iter() {
            match self.number(item) {
                Some(x) => out.push(x),
                None => {
                    self.error(item.span(), format!("`{what}` must hold numbers, found {}", item.get_ref().type_str()));
                    return None;
                }
            }
        }
        Some(out)
    }
}
