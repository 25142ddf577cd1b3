//! Stage code blocks (`[vertex]`, `[fragment]`, `[compute]`): `uses`, `code` and the line the code
//! starts on, so that `#line` maps glslang's messages back to the material file.
use std::collections::HashSet;
use std::ops::Range;

use toml::de::DeValue;

use super::{closest, Cx, Entry};
use crate::material::CodeBlock;

impl Cx {
    pub(super) fn code_block(
        &mut self,
        entry: Entry,
        is_compute: bool,
        known: &[String],
    ) -> Option<(CodeBlock, Option<[u32; 3]>)> {
        let block = entry.0.get_ref().to_string();
        let table = self.table(entry, &block)?;
        let mut uses = Vec::new();
        let mut code = None;
        let mut local_size = None;
        for (key, value) in table.iter() {
            match key.get_ref().as_ref() {
                "uses" => {
                    let DeValue::Array(items) = value.get_ref() else {
                        self.error(value.span(), "`uses` must be an array of include module names");
                        continue;
                    };
                    let mut seen = HashSet::new();
                    for item in items.iter() {
                        let Some(s) = self.string(item, "uses[]") else {
                            continue;
                        };
                        if s.contains("..") || s.starts_with('/') || s.contains('\\') {
                            self.error(item.span(), format!("include `{s}` leaves the include library")).hint =
                                Some("name a module of the library, such as `fog` or `shadow`".into());
                        } else if !known.iter().any(|k| k == s) {
                            let names: Vec<&str> = known.iter().map(String::as_str).collect();
                            let d = self.error(item.span(), format!("unknown include module `{s}`"));
                            d.label = Some("no such module in the include library".into());
                            d.hint = Some(match closest(s, &names) {
                                Some(best) => format!("did you mean `{best}`?"),
                                None => format!("modules: {}", names.join(", ")),
                            });
                        } else if !seen.insert(s.to_string()) {
                            self.error(item.span(), format!("include `{s}` is listed twice"));
                        } else {
                            uses.push((s.to_string(), item.span()));
                        }
                    }
                }
                "code" => {
                    if let Some(s) = self.string(value, &format!("{block}.code")) {
                        code = Some((s.to_string(), self.code_start_line(value.span())));
                    }
                }
                "local_size" if is_compute => match self.numbers(value, "local_size") {
                    Some(n)
                        if n.len() == 3
                            && n.iter().all(|x| *x >= 1.0 && x.fract() == 0.0)
                            && n.iter().product::<f64>() <= 1024.0 =>
                    {
                        local_size = Some([n[0] as u32, n[1] as u32, n[2] as u32]);
                    }
                    _ => {
                        self.error(
                            value.span(),
                            "`local_size` must be three positive integers with a product of at most 1024",
                        );
                    }
                },
                other => {
                    let known_keys: &[&str] =
                        if is_compute { &["uses", "code", "local_size"] } else { &["uses", "code"] };
                    self.unknown_key(key, other, &format!("in [{block}]"), known_keys);
                }
            }
        }
        let Some((code, code_line)) = code else {
            self.error(entry.0.span(), format!("[{block}] has no `code`")).hint =
                Some("add `code = '''...'''` with the stage's GLSL".into());
            return None;
        };
        // Problems in `uses` are already reported; the block is still returned so that later
        // checks do not report it missing as well.
        Some((CodeBlock { uses, code, code_line }, local_size))
    }

    /// The 1-based line of the first character of a string value's contents. TOML drops a
    /// newline straight after an opening `'''` or `"""`.
    pub(super) fn code_start_line(&self, span: Range<usize>) -> usize {
        let text = &self.file.text;
        let rest = &text[span.start.min(text.len())..];
        let mut start = span.start;
        if rest.starts_with("'''") || rest.starts_with("\"\"\"") {
            start += 3;
            let after = &text[start.min(text.len())..];
            if after.starts_with("\r\n") {
                start += 2;
            } else if after.starts_with('\n') {
                start += 1;
            }
        } else {
            start += 1;
        }
        self.file.line_col(start).0
    }
}
