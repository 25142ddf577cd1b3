//! The second half of scene validation: a parsed scene against a material library (its
//! materials, axes and values, parameters) and against the files on disk (meshes, lightmaps,
//! textures). Every problem is reported at the value in the scene file that causes it.

use std::ops::Range;
use std::path::Path;

use super::{Cx, BUILTIN_TEXTURES};
use crate::build::Library;
use crate::diagnostic::Diagnostics;
use crate::material::{Domain, Material, ParamType};
use crate::parse::closest;
use crate::scene::{ParamOverride, Scene};

/// Check a parsed scene against a material library and the files on disk: every object's
/// material exists and is a surface material; every `features` axis exists in it with a valid
/// value; every `switchable` axis exists; every parameter override names a parameter of the
/// right type and arity, inside its range; every mesh, lightmap and texture file exists.
pub fn check_against_library(scene: &Scene, library: &Library) -> Result<(), Diagnostics> {
    let mut cx = Cx { file: scene.file.clone(), diags: Diagnostics::default(), paths: Vec::new() };
    let names: Vec<&str> = library.materials.iter().map(|m| m.name.as_str()).collect();
    for o in &scene.objects {
        for (path, span) in [(Some(&o.mesh), Some(&o.spans.mesh)), (o.lightmap.as_ref(), o.spans.lightmap.as_ref())]
            .into_iter()
            .chain([(o.lightning_lightmap.as_ref(), o.spans.lightning_lightmap.as_ref())])
        {
            if let (Some(path), Some(span)) = (path, span) {
                cx.file_exists(path, span.clone(), &o.name);
            }
        }
        let Some(material) = library.materials.iter().find(|m| m.name == o.material) else {
            let d = cx
                .error(o.spans.material.clone(), format!("object `{}` uses unknown material `{}`", o.name, o.material));
            d.label = Some("no such material in the library".into());
            d.hint = Some(match closest(&o.material, &names) {
                Some(best) => format!("did you mean `{best}`?"),
                None => format!("materials: {}", names.join(", ")),
            });
            continue;
        };
        if material.domain != Domain::Surface {
            cx.error(
                o.spans.material.clone(),
                format!(
                    "material `{}` is a {} material; objects need surface materials",
                    material.name,
                    material.domain.name()
                ),
            );
            continue;
        }
        let axis_names: Vec<&str> = material.axes.iter().map(|a| a.name.as_str()).collect();
        let axis_hint = |name: &str| match closest(name, &axis_names) {
            Some(best) => format!("did you mean `{best}`? `{}` has axes: {}", material.name, axis_names.join(", ")),
            None => format!("`{}` has axes: {}", material.name, axis_names.join(", ")),
        };
        for ((axis, value), span) in o.features.iter().zip(&o.spans.features) {
            match material.axis(axis) {
                None => {
                    let hint = axis_hint(axis);
                    cx.error(span.clone(), format!("material `{}` has no axis `{axis}`", material.name)).hint =
                        Some(hint);
                }
                Some((_, a)) if !a.values.iter().any(|v| v.as_text() == *value) => {
                    let values: Vec<String> = a.values.iter().map(|v| v.as_text()).collect();
                    let d = cx.error(
                        span.clone(),
                        format!("`{value}` is not a value of axis `{axis}` of `{}`", material.name),
                    );
                    d.label = Some("unknown axis value".into());
                    d.hint = Some(format!("values: {}", values.join(", ")));
                }
                Some(_) => {}
            }
        }
        for (axis, span) in o.switchable.iter().zip(&o.spans.switchable) {
            if material.axis(axis).is_none() {
                let hint = axis_hint(axis);
                cx.error(span.clone(), format!("material `{}` has no axis `{axis}` to switch", material.name)).hint =
                    Some(hint);
            }
        }
        for ((name, value), span) in o.params.iter().zip(&o.spans.params) {
            cx.param_override(scene, material, name, value, span.clone());
        }
        for key in &o.keys {
            for ((name, value), span) in key.params.iter().zip(&key.spans) {
                cx.param_override(scene, material, name, value, span.clone());
            }
        }
    }
    if cx.diags.is_empty() {
        Ok(())
    } else {
        Err(cx.diags)
    }
}

impl Cx {
    fn file_exists(&mut self, path: &Path, span: Range<usize>, object: &str) {
        match crate::files::open_regular(path) {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let d = self.error(span, format!("object `{object}`: file `{}` does not exist", path.display()));
                d.label = Some("no such file".into());
                d.hint = Some("paths are relative to the scene file's folder".into());
            }
            Err(e) => {
                let d = self.error(span, format!("object `{object}`: file `{}`: {e}", path.display()));
                d.label = Some("not a file to read".into());
            }
        }
    }

    fn param_override(
        &mut self,
        scene: &Scene,
        material: &Material,
        name: &str,
        value: &ParamOverride,
        span: Range<usize>,
    ) {
        let Some(param) = material.params.iter().find(|p| p.name == name) else {
            let names: Vec<&str> = material.params.iter().map(|p| p.name.as_str()).collect();
            let d = self.error(span, format!("material `{}` has no parameter `{name}`", material.name));
            d.hint = Some(match closest(name, &names) {
                Some(best) => format!("did you mean `{best}`?"),
                None => format!("parameters: {}", names.join(", ")),
            });
            return;
        };
        match (&param.ty, value) {
            (ParamType::Texture2d | ParamType::TextureCube, ParamOverride::Texture(t)) => {
                if !BUILTIN_TEXTURES.contains(&t.as_str()) {
                    let path = scene.root.join(t);
                    let outside = crate::files::inside_root(&scene.files_root, &path).is_err();
                    if outside || Path::new(t).is_absolute() {
                        let d = self.error(
                            span,
                            format!(
                                "texture `{t}` of parameter `{name}` leaves the scene's root folder `{}`",
                                scene.files_root.display()
                            ),
                        );
                        d.label = Some("outside the scene's files".into());
                        d.hint = Some(format!(
                            "a texture path is relative to the scene folder and stays inside the scene's root (its \
                             folder, or `root` in [scene]; not absolute; symbolic links count where they lead); copy \
                             the texture in, or use a built-in: {}",
                            BUILTIN_TEXTURES.join(", ")
                        ));
                    } else if let Err(e) = crate::files::open_regular(&path) {
                        if e.kind() == std::io::ErrorKind::NotFound {
                            let d = self.error(
                                span,
                                format!("texture `{}` of parameter `{name}` does not exist", path.display()),
                            );
                            d.label = Some("no such file".into());
                            d.hint = Some(format!(
                                "a path relative to the scene folder, or a built-in: {}",
                                BUILTIN_TEXTURES.join(", ")
                            ));
                        } else {
                            let d =
                                self.error(span, format!("texture `{}` of parameter `{name}`: {e}", path.display()));
                            d.label = Some("not a file to read".into());
                        }
                    }
                }
            }
            (ty, ParamOverride::Scalars(v)) if ty.components().is_some() => {
                let n = ty.components().unwrap_or(1);
                let arity_ok = if *ty == ParamType::Color { v.len() == 3 || v.len() == 4 } else { v.len() == n };
                if !arity_ok {
                    let want = if *ty == ParamType::Color { "3 or 4".to_string() } else { n.to_string() };
                    self.error(
                        span,
                        format!("parameter `{name}` is a {}: it needs {want} components, found {}", ty.name(), v.len()),
                    );
                    return;
                }
                if let Some(problem) = v.iter().find_map(|x| crate::narrow::f32_narrowing_problem(*x)) {
                    let d = self.error(span, format!("parameter `{name}`: {problem}"));
                    d.label = Some("not a 32-bit float".into());
                    d.hint = Some(crate::narrow::NARROWING_HINT.into());
                    return;
                }
                if *ty == ParamType::Int && v[0].fract() != 0.0 {
                    self.error(span, format!("parameter `{name}` is an int, but the value is {}", v[0]));
                    return;
                }
                if let Some((lo, hi)) = param.range {
                    if v[0] < lo || v[0] > hi {
                        let d = self.error(
                            span,
                            format!("value {} of parameter `{name}` is outside its range [{lo}, {hi}]", v[0]),
                        );
                        d.label = Some("out of range".into());
                        d.hint = Some(format!("the range is declared in {}", material.file.name));
                    }
                }
            }
            (ty, _) => {
                let expected = if ty.components().is_some() { "numbers" } else { "a texture name" };
                self.error(span, format!("parameter `{name}` is a {}: it takes {expected}", ty.name()));
            }
        }
    }
}
