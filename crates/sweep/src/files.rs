//! The files a case names (`wheel_profile_file`, `rail_profile_file`, a `rail_roughness` band
//! table): read here, relative to the case or study file's folder, and handed to the core, which
//! parses and checks them ([`wheelflat_core::Case::load_file`]). The core reads no files.

use std::path::Path;
use wheelflat_core::{Case, Error};

/// Reads every file `case` names, a relative path taken from `base` (the folder of the case or
/// study file; the working folder when the case has none), and loads it into the case. A missing
/// or unreadable file is [`Error::File`] naming the parameter and the path, as is every error of
/// its content (with its line).
pub fn load_case_files(case: &mut Case, base: &Path) -> Result<(), Error> {
    for (parameter, path) in case.files() {
        let full = base.join(&path);
        let text = std::fs::read_to_string(&full).map_err(|e| Error::File {
            parameter: parameter.to_string(),
            file: path.clone(),
            line: None,
            message: format!("cannot read {}: {e}", full.display()),
        })?;
        case.load_file(parameter, &text)?;
    }
    Ok(())
}

/// The folder relative paths in a case or study file start from: the file's own folder.
pub fn base_of(file: &Path) -> &Path {
    file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_file_names_the_parameter_and_the_path() {
        let mut case = Case::from_json_str(r#"{"flat_shape": "profile", "wheel_profile_file": "nope.csv"}"#).unwrap();
        let e = load_case_files(&mut case, Path::new("/nonexistent-dir")).unwrap_err().to_string();
        assert!(
            e.starts_with("parameter `wheel_profile_file`: file `nope.csv`: cannot read /nonexistent-dir/nope.csv"),
            "{e}"
        );
        assert!(e.is_empty() || case.resolve().is_err());
    }
}
