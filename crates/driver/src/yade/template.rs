//! Scripts for YADE: `yade-scripts/scene.py.tmpl` (the scene of a resolved case and its bonds)
//! followed by the template of one kind of run, which the module running that kind owns. The
//! constants a template shares with our side (CSV headers, limits) are filled in from Rust as
//! `@NAME@`, so that each is written once.

use super::YadeConfig;
use crate::case::ResolvedCase;
use crate::error::DemparError;
use std::path::{Path, PathBuf};

const SCENE: &str = include_str!("../../../../yade-scripts/scene.py.tmpl");

/// One run template: its file in `yade-scripts/`, its text (built in, so that the binary works
/// from any directory), and the constants it is filled with.
pub struct Template {
    /// The script's name, `<name>.py`.
    pub name: &'static str,
    /// The file in `yade-scripts/` (or in `--yade-scripts DIR`, which replaces the built-in text).
    pub file: &'static str,
    pub text: &'static str,
    pub constants: fn() -> Vec<(&'static str, String)>,
}

impl YadeConfig {
    fn template_text(&self, file: &str, built_in: &str) -> Result<String, DemparError> {
        match &self.scripts_dir {
            None => Ok(built_in.to_string()),
            Some(d) => {
                let p = d.join(file);
                std::fs::read_to_string(&p)
                    .map_err(|e| DemparError::Input(format!("{}: cannot read YADE template: {e}", p.display())))
            }
        }
    }

    /// A digest of the scene template and `t` as this configuration reads them: a YADE result
    /// depends on the script, not on the rest of our binary.
    pub fn template_fingerprint(&self, t: &Template) -> Result<String, DemparError> {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        h.update(self.template_text("scene.py.tmpl", SCENE)?);
        h.update(self.template_text(t.file, t.text)?);
        for (k, v) in (t.constants)() {
            h.update(format!("{k}={v}"));
        }
        Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
    }

    /// Writes `case.json` and the script into `dir`. Returns the script's path.
    pub fn render(&self, case: &ResolvedCase, dir: &Path, t: &Template) -> Result<PathBuf, DemparError> {
        let case_path = dir.join("case.json");
        crate::fsutil::write_atomic(&case_path, serde_json::to_string_pretty(case).unwrap().as_bytes())?;
        let scene = self.template_text("scene.py.tmpl", SCENE)?;
        let part = self.template_text(t.file, t.text)?;
        let script = fill(&format!("{scene}\n{part}"), &(t.constants)()).map_err(|name| {
            DemparError::Input(format!("{}: no value for the placeholder @{name}@ of the YADE template", t.file))
        })?;
        let script_path = dir.join(format!("{}.py", t.name));
        crate::fsutil::write_atomic(&script_path, script.as_bytes())?;
        Ok(script_path)
    }
}

/// The script with every `@NAME@` replaced by its value. Paths are relative to the script's
/// directory (YADE runs there), so that the written directory can be moved and re-run with
/// `cd DIR && yade -n -x <script>.py`. Returns the first placeholder left without a value.
fn fill(text: &str, constants: &[(&str, String)]) -> Result<String, String> {
    let mut out = text.replace("@CASE_JSON_PATH@", "'case.json'").replace("@OUT_DIR@", "'.'");
    for (name, value) in constants {
        out = out.replace(&format!("@{name}@"), value);
    }
    // A placeholder is `@` + capitals and underscores + `@`.
    let mut rest = out.as_str();
    while let Some(a) = rest.find('@') {
        let tail = &rest[a + 1..];
        if let Some(b) = tail.find('@') {
            let name = &tail[..b];
            if !name.is_empty() && name.chars().all(|c| c.is_ascii_uppercase() || c == '_') {
                return Err(name.to_string());
            }
        }
        rest = tail;
    }
    Ok(out)
}

/// A string constant for a Python template: its repr.
pub fn py_str(s: &str) -> String {
    format!("{s:?}")
}

#[cfg(test)]
mod tests {
    use super::fill;

    #[test]
    fn every_placeholder_is_filled_or_named() {
        let c = [("HEADER", "'a,b'".to_string())];
        assert_eq!(fill("x = @HEADER@\np = @OUT_DIR@", &c).unwrap(), "x = 'a,b'\np = '.'");
        assert_eq!(fill("x = @HEADR@", &c).unwrap_err(), "HEADR");
        // An e-mail address or a decorator is not a placeholder.
        assert!(fill("# a@b.c\n@property\ndef f(): pass", &c).is_ok());
    }
}
