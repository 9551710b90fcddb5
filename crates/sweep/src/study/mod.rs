//! Study files: a base case, a grid of axes, optional zipped groups, and their expansion into
//! grid points; a limit search's block and a map's block. Plain data, parsed and checked: what
//! runs a study ([`crate::job`], [`crate::sweep`], [`crate::limit`]) and what draws it
//! ([`crate::outputs`]) build on this, never the other way round.
//!
//! ```
//! let study = wheelflat_sweep::study::Study::from_json_str(r#"{
//!     "name": "demo", "description": "two speeds × two loads",
//!     "base": {"flat_length_m": 0.072},
//!     "grid": {"speed_m_s": {"start": 10, "stop": 20, "step": 10}, "static_load_n": [44000, 100000]}
//! }"#).unwrap();
//! let points = study.points().unwrap();
//! assert_eq!(points.len(), 4);
//! // The first axis varies slowest, as in nested loops written in the file's order.
//! assert_eq!((points[1].speed_m_s, points[1].static_load_n), (10.0, 100000.0));
//! ```

mod axes;
mod limit;
mod map;
mod statistics;

pub(crate) use axes::{field_error, Budget};
pub use axes::{Axis, Values};
pub use limit::{Limit, LIMIT_KEYS};
pub use map::{numeric_axes, numeric_parameter, MapBlock, MAP_KEYS};
use serde_json::{json, Map, Value};
pub use statistics::{StatisticsBlock, DEFAULT_QUANTILES, DEFAULT_STATISTICS_FIELDS, STATISTICS_KEYS};
use wheelflat_core::error::{shown_fixed, Shown};
use wheelflat_core::{Case, Error, LoadSet, Result, Summary};

/// The most points a study may have when it states no `max_points`.
pub const DEFAULT_MAX_POINTS: usize = 10_000_000;

/// A parsed study file.
///
/// Invariant: every axis is non-empty, every name is a case parameter and appears once.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The study's name; the default output folder is `results/<name>/`.
    pub name: String,
    /// What the study is for.
    pub description: String,
    /// The base case, as given (parameters left out take docs/model.md's defaults).
    pub base: Map<String, Value>,
    /// The axes, slowest first: the grid's in the file's order, then the zip groups.
    pub axes: Vec<Axis>,
    /// The stated limit on the number of points, if any.
    pub max_points: Option<usize>,
    /// The design questions, in the file's order: none, the one `"choose"` object, or each of a
    /// `"choose"` list.
    pub choose: Vec<Choose>,
    /// The limit search, if any: then the axes are the combinations searched (see [`crate::limit`]).
    pub limit: Option<Limit>,
    /// What `map.svg` shows, if the study says (see [`crate::map`]).
    pub map: Option<MapBlock>,
    /// The statistics over realisations that `statistics.parquet` gives, if the study asks (see
    /// [`crate::statistics`]).
    pub statistics: Option<StatisticsBlock>,
    /// The summary fields the study needs, if it says (`"fields"`): the track loads that none of
    /// them (nor its `choose`, `limit` or `map`) reads are not computed, and their fields are
    /// NaN in its outputs. `None`: every field.
    pub fields: Option<Vec<String>>,
    /// The study file's JSON, as parsed (recorded in the outputs).
    pub json: Value,
    /// The files its cases name (`wheel_profile_file`, `rail_profile_file`, a `rail_roughness`
    /// band table), each read once by [`Study::load_files`] and handed to every point that names
    /// it; empty until then (a point that names a file is then refused, as the core refuses a
    /// case whose file was not loaded). Their contents' hashes go into the checkpoints' manifest
    /// and the outputs' metadata, so that an edited file is not resumed as the old one.
    pub files: Vec<StudyFile>,
}

/// A file a study's cases name, read once for the whole study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyFile {
    /// The parameter that names it.
    pub parameter: String,
    /// Its path as the study gives it (relative to the study file's folder).
    pub path: String,
    /// The FNV-1a 64-bit hash of its bytes, as 16 hex digits: what identifies its content in
    /// checkpoints and metadata.
    pub content_fnv1a64: String,
    /// Its parsed table; `None` for a study rebuilt from an output's metadata (a merge), which
    /// runs no point.
    pub table: Option<std::sync::Arc<wheelflat_core::excitation::Table>>,
}

/// The metadata key that lists a study's files with their content hashes.
pub const FILES_METADATA_KEY: &str = "wheelflat.files";

/// The FNV-1a 64-bit hash of `bytes`, as 16 hex digits (a file's identity in checkpoints: not a
/// cryptographic hash, a check that the file is the one the checkpoints were computed from).
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The keys of a study file.
pub const STUDY_KEYS: [&str; 11] =
    ["name", "description", "base", "grid", "zip", "max_points", "choose", "limit", "map", "statistics", "fields"];

/// A design question a study answers: which value of `parameter` gives the lowest worst-case
/// `field` (a summary field, `peak_force_n` when left out) in each band of speeds
/// (`{"parameter": …, "speed_bands_m_s": [5, 10, 20, 40], "field": "peak_ballast_force_n_m"}`).
#[derive(Debug, Clone, PartialEq)]
pub struct Choose {
    /// The swept parameter to choose, for example `pad_stiffness_n_m2`.
    pub parameter: String,
    /// The band edges (m/s), increasing; the last band includes its upper edge.
    pub speed_bands_m_s: Vec<f64>,
    /// The summary field whose worst value over a band is minimised, for example `peak_force_n`.
    pub field: String,
}

/// The keys of a range (`{"start": …, "stop": …, "step": …}`).
pub const RANGE_KEYS: [&str; 3] = ["start", "stop", "step"];
/// The keys of a `choose` object.
pub const CHOOSE_KEYS: [&str; 3] = ["parameter", "speed_bands_m_s", "field"];

/// The summary fields a design answer reports for its chosen value, beside the one it minimises:
/// what the choice costs in contact force, rail bending moment, pad and ballast force.
pub const CRITERIA: [&str; 4] =
    ["peak_force_n", "peak_bending_moment_nm", "peak_pad_force_n_m", "peak_ballast_force_n_m"];

/// The field a choice minimises when its `"field"` is left out.
pub const DEFAULT_CHOOSE_FIELD: &str = "peak_force_n";

impl Limit {
    /// The runs a plain grid of the scan's resolution takes: combinations × scan values.
    pub fn plain_grid_runs(&self, study: &Study) -> usize {
        study.count() * self.scan_values().len()
    }
}

impl Study {
    /// Parses a study from JSON text; a key given twice in one object is an error.
    pub fn from_json_str(text: &str) -> Result<Study> {
        let value: Value = wheelflat_core::json::parse(text)?;
        Study::from_json(value)
    }

    /// Parses a study from a JSON value, checking names, axes and ranges.
    pub fn from_json(json: Value) -> Result<Study> {
        let obj = json.as_object().ok_or_else(|| field_error("(study)", &json, "expected a JSON object"))?;
        for key in obj.keys() {
            if !STUDY_KEYS.contains(&key.as_str()) {
                let suggestion = wheelflat_core::case::suggest(key, &STUDY_KEYS);
                return Err(Error::UnknownParameter { name: key.clone(), suggestion });
            }
        }
        let text = |key: &str, required: bool| -> Result<String> {
            match obj.get(key) {
                Some(Value::String(s)) if !s.is_empty() || !required => Ok(s.clone()),
                None if !required => Ok(String::new()),
                other => Err(field_error(key, other.unwrap_or(&Value::Null), "expected a non-empty string")),
            }
        };
        let name = text("name", true)?;
        if !name.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)) || name.starts_with('.') {
            return Err(field_error(
                "name",
                &Value::String(name),
                "letters, digits, '-', '_' and '.' only (it names a folder)",
            ));
        }
        let description = text("description", false)?;
        let base = match obj.get("base") {
            None => Map::new(),
            Some(Value::Object(m)) => m.clone(),
            Some(v) => return Err(field_error("base", v, "expected an object of case parameters")),
        };
        // The base alone must be a valid set of parameter values (names and types).
        Case::default().apply(&base).map_err(|e| renamed(e, |f| format!("base.{f}")))?;
        let max_points = match obj.get("max_points") {
            None | Some(Value::Null) => None,
            Some(v) => match v.as_u64() {
                Some(n) if n >= 1 => Some(n as usize),
                _ => return Err(field_error("max_points", v, "expected a whole number of at least 1")),
            },
        };
        // The product of the axes is checked against the limit as the axes are built, so a huge
        // grid is refused before its values take any memory.
        let mut budget =
            Budget { limit: max_points.unwrap_or(DEFAULT_MAX_POINTS), stated: max_points.is_some(), points: 1 };
        let mut axes = Vec::new();
        match obj.get("grid") {
            None => {}
            Some(Value::Object(grid)) => {
                for (param, spec) in grid {
                    let field = format!("grid.{param}");
                    let values = axis_values(&field, spec, &budget)?;
                    budget.take(&field, values.len())?;
                    axes.push(Axis { names: vec![param.clone()], columns: vec![values] });
                }
            }
            Some(v) => return Err(field_error("grid", v, "expected an object mapping parameter names to value lists")),
        }
        match obj.get("zip") {
            None => {}
            Some(Value::Array(groups)) => {
                for (g, group) in groups.iter().enumerate() {
                    let axis = zip_axis(g, group, &budget)?;
                    budget.take(&format!("zip[{g}]"), axis.len())?;
                    axes.push(axis);
                }
            }
            Some(v) => {
                return Err(field_error(
                    "zip",
                    v,
                    "expected a list of objects, each mapping parameters to equal-length lists",
                ))
            }
        }
        let mut seen = std::collections::HashSet::new();
        for axis in &axes {
            for n in &axis.names {
                if !Case::NAMES.contains(&n.as_str()) {
                    return Err(wheelflat_core::case::unknown_parameter(n));
                }
                if !seen.insert(n.clone()) {
                    return Err(field_error(
                        n,
                        &Value::String(n.clone()),
                        "is swept twice: give each parameter one axis",
                    ));
                }
            }
        }
        let choose = match obj.get("choose") {
            None | Some(Value::Null) => Vec::new(),
            Some(Value::Array(list)) if !list.is_empty() => list
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    parse_choose(v, &axes).map_err(|e| renamed(e, |f| f.replacen("choose", &format!("choose[{i}]"), 1)))
                })
                .collect::<Result<Vec<Choose>>>()?,
            Some(v @ Value::Array(_)) => {
                return Err(field_error("choose", v, "expected a choice object or a non-empty list of them"))
            }
            Some(v) => vec![parse_choose(v, &axes)?],
        };
        let limit = match obj.get("limit") {
            None | Some(Value::Null) => None,
            Some(v) => Some(limit::parse_limit(v, &axes, &budget)?),
        };
        if limit.is_some() && !choose.is_empty() {
            return Err(field_error(
                "choose",
                &obj["choose"],
                "a limit study has no grid of peaks to choose from: give either `choose` or `limit`",
            ));
        }
        let map = match obj.get("map") {
            None | Some(Value::Null) => None,
            Some(v) => Some(map::parse_map_block(v, &axes)?),
        };
        let statistics = match obj.get("statistics") {
            None | Some(Value::Null) => None,
            Some(v) => Some(statistics::parse_statistics(v, &axes)?),
        };
        if limit.is_some() && statistics.is_some() {
            return Err(field_error(
                "statistics",
                &obj["statistics"],
                "a limit study has no grid of points to summarise: give either `statistics` or `limit`",
            ));
        }
        let fields = match obj.get("fields") {
            None | Some(Value::Null) => None,
            Some(v) => Some(parse_fields(v)?),
        };
        Ok(Study {
            name,
            description,
            base,
            axes,
            max_points,
            choose,
            limit,
            map,
            statistics,
            fields,
            json,
            files: Vec::new(),
        })
    }

    /// Every (parameter, path) of a file that some point names: from the base and from each value
    /// of each axis (a file parameter may be swept), in that order, each once.
    pub fn named_files(&self) -> Result<Vec<(&'static str, String)>> {
        let mut out: Vec<(&'static str, String)> = Vec::new();
        let mut add = |json: &Map<String, Value>| -> Result<()> {
            let mut case = Case::default();
            case.apply(json)?;
            for f in case.files() {
                if !out.contains(&f) {
                    out.push(f);
                }
            }
            Ok(())
        };
        add(&self.base)?;
        for axis in &self.axes {
            for k in 0..axis.len() {
                let mut json = self.base.clone();
                for (n, v) in axis.names.iter().zip(&axis.columns) {
                    json.insert(n.clone(), v.get(k));
                }
                add(&json)?;
            }
        }
        Ok(out)
    }

    /// Reads every file the study's points name, each once, relative to `base` (the study file's
    /// folder, [`crate::files::base_of`]): parsed and checked as `simulate` does for a case, with
    /// the same errors (the parameter, the file, the line), and kept for every point.
    pub fn load_files(&mut self, base: &std::path::Path) -> Result<()> {
        let mut files = Vec::new();
        for (parameter, path) in self.named_files()? {
            let full = base.join(&path);
            let bytes = std::fs::read(&full).map_err(|e| Error::File {
                parameter: parameter.to_string(),
                file: path.clone(),
                line: None,
                message: format!("cannot read {}: {e}", full.display()),
            })?;
            let text = String::from_utf8(bytes.clone()).map_err(|e| Error::File {
                parameter: parameter.to_string(),
                file: path.clone(),
                line: None,
                message: format!("cannot read {}: not UTF-8 text ({e})", full.display()),
            })?;
            let mut case = Case::default();
            let mut one = Map::new();
            one.insert(parameter.to_string(), Value::String(path.clone()));
            case.apply(&one)?;
            case.load_file(parameter, &text)?;
            files.push(StudyFile {
                parameter: parameter.to_string(),
                path,
                content_fnv1a64: fnv1a64(&bytes),
                table: case.loaded_table(parameter),
            });
        }
        self.files = files;
        Ok(())
    }

    /// The study's files with their content hashes, as the manifest and the metadata record them.
    pub fn files_json(&self) -> Value {
        Value::Array(
            self.files
                .iter()
                .map(|f| json!({"parameter": f.parameter, "path": f.path, "fnv1a64": f.content_fnv1a64}))
                .collect(),
        )
    }

    /// The track loads its runs compute: those the summary fields it names read, and those its
    /// `choose` (its field and the criteria it reports, [`CRITERIA`]), `limit` and
    /// `map` read; when it names no `fields`, those of every summary field
    /// (all but the sleeper's displacement, which no summary field reads).
    pub fn loads(&self) -> LoadSet {
        let Some(fields) = &self.fields else {
            return LoadSet::for_summary_fields(&Summary::NAMES).expect("summary fields");
        };
        let mut names: Vec<&str> = fields.iter().map(String::as_str).collect();
        names.extend(self.choose.iter().map(|c| c.field.as_str()));
        // A choice reports what the chosen value costs in every criterion.
        if !self.choose.is_empty() {
            names.extend(CRITERIA);
        }
        names.extend(self.limit.iter().map(|l| l.field.as_str()));
        names.extend(self.map.iter().filter_map(|m| m.field.as_deref()));
        names.extend(self.statistics.iter().flat_map(|s| s.fields.iter().map(String::as_str)));
        // Every name was checked when the study was parsed, or names a case parameter (a map's
        // field may): those read no load.
        let known: Vec<&str> = names.into_iter().filter(|n| Summary::NAMES.contains(n)).collect();
        LoadSet::for_summary_fields(&known).expect("summary fields")
    }

    /// The number of grid points.
    pub fn count(&self) -> usize {
        self.axes.iter().map(Axis::len).fold(1usize, |n, k| n.saturating_mul(k))
    }

    /// The parameter values of point `index` (0-based, grid order), base first, axes over it.
    pub fn point_json(&self, index: usize) -> Map<String, Value> {
        let mut map = self.base.clone();
        let mut rest = index;
        for axis in self.axes.iter().rev() {
            let k = rest % axis.len();
            rest /= axis.len();
            for (n, v) in axis.names.iter().zip(&axis.columns) {
                map.insert(n.clone(), v.get(k));
            }
        }
        map
    }

    /// The case of point `index`, not yet checked for ranges.
    pub fn case(&self, index: usize) -> Result<Case> {
        let mut case = Case::default();
        case.apply(&self.point_json(index))?;
        for (parameter, path) in case.files() {
            let loaded = self.files.iter().find(|f| f.parameter == parameter && f.path == path);
            if let Some(table) = loaded.and_then(|f| f.table.clone()) {
                case.put_table(parameter, table)?;
            }
        }
        Ok(case)
    }

    /// Every point's case, each checked against the allowed ranges; the first bad point is the
    /// error, named with its index and values.
    pub fn points(&self) -> Result<Vec<Case>> {
        (0..self.count()).map(|i| self.checked_case(i)).collect()
    }

    /// Checks every point against the allowed ranges, keeping none of them in memory.
    pub fn check_points(&self) -> Result<()> {
        (0..self.count()).try_for_each(|i| self.checked_case(i).map(|_| ()))
    }

    /// The case of point `index`, checked against the allowed ranges; an error names the point.
    fn checked_case(&self, index: usize) -> Result<Case> {
        let case = self.case(index)?;
        case.resolve().map_err(|e| self.at_point(index, e))?;
        Ok(case)
    }

    /// The names of the swept parameters, slowest axis first.
    pub fn swept_names(&self) -> Vec<String> {
        self.axes.iter().flat_map(|a| a.names.iter().cloned()).collect()
    }

    pub(crate) fn at_point(&self, index: usize, e: Error) -> Error {
        let at: Vec<String> = self
            .axes
            .iter()
            .flat_map(|a| a.names.iter())
            .map(|n| format!("{n}={}", self.point_json(index)[n]))
            .collect();
        match e {
            Error::InvalidParameter { field, value, allowed } => {
                let at = if at.is_empty() { String::new() } else { format!(": {}", at.join(", ")) };
                Error::InvalidParameter { field, value, allowed: format!("{allowed} (at grid point {index}{at})") }
            }
            other => other,
        }
    }
}

/// How peaks and the minimum are refined, as every output's metadata states it.
pub const PEAK_REFINEMENT: &str = "parabola through the three samples around the extreme";

/// The key-value metadata of every output of `study`: the study, the engine version, the method
/// settings, the swept names, how peaks are refined.
pub fn metadata(study: &Study) -> Vec<(String, String)> {
    let mut base = Case::default();
    let _ = base.apply(&study.base); // checked when the study was parsed
    let base = base.to_json();
    let method: serde_json::Map<String, Value> =
        ["time_step_s", "green_horizon_s", "green_max_frequency_hz", "green_frequency_step_hz", "solver_method"]
            .iter()
            .map(|k| (k.to_string(), base[*k].clone()))
            .collect();
    let mut meta = vec![
        ("wheelflat.study".to_string(), study.json.to_string()),
        ("wheelflat.engine_version".to_string(), wheelflat_core::VERSION.to_string()),
        ("wheelflat.method".to_string(), Value::Object(method).to_string()),
        ("wheelflat.swept".to_string(), json!(study.swept_names()).to_string()),
        ("wheelflat.peak_refinement".to_string(), PEAK_REFINEMENT.to_string()),
    ];
    // Only a study that names files has the key: every other output's metadata is as before.
    if !study.files.is_empty() {
        meta.push((FILES_METADATA_KEY.to_string(), study.files_json().to_string()));
    }
    meta
}

/// A study's `fields`: a non-empty list of summary field names, each once.
fn parse_fields(v: &Value) -> Result<Vec<String>> {
    let list = match v {
        Value::Array(list) if !list.is_empty() => list,
        other => return Err(field_error("fields", other, "expected a non-empty list of summary field names")),
    };
    let mut names: Vec<String> = Vec::new();
    for (i, item) in list.iter().enumerate() {
        let field = format!("fields[{i}]");
        match item.as_str() {
            Some(name) if Summary::NAMES.contains(&name) => {
                if names.iter().any(|n| n == name) {
                    return Err(field_error(&field, item, "is named twice: name each field once"));
                }
                names.push(name.to_string());
            }
            _ => {
                let hint = item.as_str().and_then(|s| wheelflat_core::case::suggest(s, &Summary::NAMES));
                let hint = hint.map(|h| format!("; did you mean `{h}`?")).unwrap_or_default();
                return Err(field_error(
                    &field,
                    item,
                    &format!("not a summary field: expected one of {}{hint}", Summary::NAMES.join(", ")),
                ));
            }
        }
    }
    Ok(names)
}

fn parse_choose(v: &Value, axes: &[Axis]) -> Result<Choose> {
    let parameter = v.get("parameter").and_then(Value::as_str).unwrap_or("");
    if !axes.iter().any(|a| a.names.iter().any(|n| n == parameter)) {
        return Err(field_error(
            "choose.parameter",
            v.get("parameter").unwrap_or(&Value::Null),
            "must name a swept parameter",
        ));
    }
    let bands = v.get("speed_bands_m_s").and_then(Value::as_array).cloned().unwrap_or_default();
    let edges: Vec<f64> = bands.iter().filter_map(Value::as_f64).collect();
    if edges.len() < 2 || edges.len() != bands.len() || edges.windows(2).any(|w| w[1] <= w[0]) {
        return Err(field_error(
            "choose.speed_bands_m_s",
            v.get("speed_bands_m_s").unwrap_or(&Value::Null),
            "expected at least two increasing speeds (m/s), the band edges",
        ));
    }
    for key in v.as_object().map(|o| o.keys().cloned().collect::<Vec<_>>()).unwrap_or_default() {
        if !CHOOSE_KEYS.contains(&key.as_str()) {
            return Err(field_error(
                &format!("choose.{key}"),
                &v[&key],
                "a choice has only parameter, speed_bands_m_s and field",
            ));
        }
    }
    let field = match v.get("field") {
        None | Some(Value::Null) => DEFAULT_CHOOSE_FIELD,
        Some(f) => match f.as_str() {
            Some(name) if Summary::NAMES.contains(&name) && name != "flat_passages" => name,
            _ => {
                let names: Vec<&str> = Summary::NAMES.iter().copied().filter(|n| *n != "flat_passages").collect();
                return Err(field_error(
                    "choose.field",
                    f,
                    &format!("must name a summary field: one of {}", names.join(", ")),
                ));
            }
        },
    };
    Ok(Choose { parameter: parameter.to_string(), speed_bands_m_s: edges, field: field.to_string() })
}

/// The same error about a field renamed by `rename` (for example into `base.…` or `grid.…`).
fn renamed(e: Error, rename: impl Fn(&str) -> String) -> Error {
    match e {
        Error::InvalidParameter { field, value, allowed } => {
            Error::InvalidParameter { field: rename(&field), value, allowed }
        }
        other => other,
    }
}

/// The values of one axis: a non-empty list, or {"start", "stop", "step"} with stop included when
/// it falls on the grid.
fn axis_values(field: &str, spec: &Value, budget: &Budget) -> Result<Values> {
    let values = match spec {
        Value::Array(list) => Values::List(list.clone()),
        Value::Object(range) => range_values(field, range, budget)?,
        other => {
            return Err(field_error(
                field,
                other,
                "expected a list of values or {\"start\": …, \"stop\": …, \"step\": …}",
            ));
        }
    };
    if values.is_empty() {
        return Err(field_error(field, spec, "the axis is empty: give at least one value"));
    }
    // Each value must be of the parameter's type (ranges are checked per point later): a list's
    // every value, a range's first and last.
    let param = field.rsplit(['.']).next().unwrap_or(field);
    if Case::NAMES.contains(&param) {
        let check: Vec<usize> = match &values {
            Values::List(v) => (0..v.len()).collect(),
            Values::Range { len, .. } => vec![0, len - 1],
        };
        for k in check {
            Case::default().set(param, &values.get(k)).map_err(|e| renamed(e, |_| field.to_string()))?;
        }
    }
    Ok(values)
}

fn range_values(field: &str, range: &Map<String, Value>, budget: &Budget) -> Result<Values> {
    for k in range.keys() {
        if !RANGE_KEYS.contains(&k.as_str()) {
            return Err(field_error(&format!("{field}.{k}"), &range[k], "a range has only start, stop and step"));
        }
    }
    let get = |k: &str| -> Result<f64> {
        let v = range.get(k).unwrap_or(&Value::Null);
        v.as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| field_error(&format!("{field}.{k}"), v, "expected a finite number"))
    };
    let (start, stop, step) = (get("start")?, get("stop")?, get("step")?);
    if step == 0.0 {
        return Err(field_error(&format!("{field}.step"), &range["step"], "must not be 0"));
    }
    if (stop - start) * step < 0.0 {
        return Err(field_error(
            &format!("{field}.step"),
            &range["step"],
            &format!("has the wrong sign: it must go from start = {} towards stop = {}", start.shown(), stop.shown()),
        ));
    }
    let n = ((stop - start) / step + 1e-9).floor();
    if !(n < budget.room() as f64) {
        if budget.stated {
            return Err(budget.over(field, n + 1.0));
        }
        let allowed = format!(
            "gives {} values: more values than a study may have ({} points in all)",
            shown_fixed(n + 1.0, 0),
            budget.limit
        );
        return Err(field_error(&format!("{field}.step"), &range["step"], &allowed));
    }
    let len = n as usize + 1;
    let last = start + n * step;
    if !last.is_finite() {
        return Err(field_error(&format!("{field}.stop"), &range["stop"], "the range overflows the largest number"));
    }
    Ok(Values::Range { start, step, len })
}

fn zip_axis(g: usize, group: &Value, budget: &Budget) -> Result<Axis> {
    let field = format!("zip[{g}]");
    let obj = group
        .as_object()
        .ok_or_else(|| field_error(&field, group, "expected an object mapping parameters to equal-length lists"))?;
    if obj.is_empty() {
        return Err(field_error(&field, group, "the group is empty: give at least one parameter"));
    }
    let mut names = Vec::new();
    let mut columns = Vec::new();
    for (param, spec) in obj {
        names.push(param.clone());
        columns.push(axis_values(&format!("{field}.{param}"), spec, budget)?);
    }
    let len = columns[0].len();
    if let Some((i, c)) = columns.iter().enumerate().find(|(_, c)| c.len() != len) {
        return Err(field_error(
            &format!("{field}.{}", names[i]),
            &obj[&names[i]],
            &format!(
                "has {} values, but every list of a zip group must have the same length: {} has {len}",
                c.len(),
                names[0]
            ),
        ));
    }
    Ok(Axis { names, columns })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> Error {
        Study::from_json_str(text).unwrap_err()
    }

    /// Each file is read and parsed once for the study: every point that names it holds the one
    /// table; a swept file parameter's files are each loaded; without `load_files` a point that
    /// names a file is refused by the core as not loaded; the hash is of the content.
    #[test]
    fn a_studys_files_are_read_once_and_shared_by_its_points() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.csv"), "x_m,rail_height_m\n1,0\n1.1,-1e-4\n1.2,0\n").unwrap();
        std::fs::write(dir.path().join("b.csv"), "x_m,rail_height_m\n1,0\n1.1,-2e-4\n1.2,0\n").unwrap();
        let text = r#"{"name": "f", "base": {"flat_shape": "none", "duration_s": 0.2},
                       "grid": {"rail_profile_file": ["a.csv", "b.csv"], "speed_m_s": [10, 20, 30]}}"#;
        let mut study = Study::from_json_str(text).unwrap();
        let unloaded = study.case(0).unwrap().resolve().unwrap_err().to_string();
        assert!(unloaded.contains("the file was not loaded"), "{unloaded}");
        study.load_files(dir.path()).unwrap();
        assert_eq!(study.files.len(), 2);
        let table = |i: usize| study.case(i).unwrap().loaded_table("rail_profile_file").unwrap();
        assert!(std::sync::Arc::ptr_eq(&table(0), &table(2)), "points 0-2 share a.csv's one table");
        assert!(!std::sync::Arc::ptr_eq(&table(0), &table(3)));
        assert_eq!(table(4).file(), "b.csv");
        assert!(study.check_points().is_ok());
        assert_ne!(study.files[0].content_fnv1a64, study.files[1].content_fnv1a64);
        // FNV-1a 64 of "a" (the published test vector).
        assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
        assert_eq!(study.files_json()[1]["path"], "b.csv");
    }

    #[test]
    fn ranges_include_stop_on_grid_and_round_cleanly() {
        let s =
            Study::from_json_str(r#"{"name":"a","grid":{"speed_m_s":{"start":0.1,"stop":0.5,"step":0.1}}}"#).unwrap();
        let v: Vec<f64> = (0..s.count()).map(|i| s.case(i).unwrap().speed_m_s).collect();
        assert_eq!(v, vec![0.1, 0.2, 0.3, 0.4, 0.5]);
        let s = Study::from_json_str(r#"{"name":"a","grid":{"speed_m_s":{"start":40,"stop":1,"step":-13}}}"#).unwrap();
        let v: Vec<f64> = (0..s.count()).map(|i| s.case(i).unwrap().speed_m_s).collect();
        assert_eq!(v, vec![40.0, 27.0, 14.0, 1.0]);
    }

    #[test]
    fn zip_groups_vary_together() {
        let s = Study::from_json_str(
            r#"{"name":"a","grid":{"speed_m_s":[5,10]},"zip":[{"flat_length_m":[0.072,0.12],"flat_depth_m":[0.0006,0.0016]}]}"#,
        )
        .unwrap();
        assert_eq!(s.count(), 4);
        let c = s.case(3).unwrap();
        assert_eq!((c.speed_m_s, c.flat_length_m, c.flat_depth_m), (10.0, 0.12, Some(0.0016)));
    }

    #[test]
    fn bad_studies_name_the_field() {
        assert_eq!(err(r#"{"name":"a","grid":{"speed_m_s":[]}}"#).field(), Some("grid.speed_m_s"));
        assert_eq!(
            err(r#"{"name":"a","grid":{"speed_m_s":{"start":1,"stop":2,"step":0}}}"#).field(),
            Some("grid.speed_m_s.step")
        );
        assert_eq!(
            err(r#"{"name":"a","grid":{"speed_m_s":{"start":1,"stop":2,"step":-1}}}"#).field(),
            Some("grid.speed_m_s.step")
        );
        assert_eq!(err(r#"{"name":"a","grid":{"pad_stifness_n_m2":[1e8]}}"#).field(), Some("pad_stifness_n_m2"));
        assert_eq!(err(r#"{"name":"a","max_points":3,"grid":{"speed_m_s":[1,2,3,4]}}"#).field(), Some("max_points"));
        assert_eq!(
            err(r#"{"name":"a","grid":{"vehicle_model":["vehicle","trolley"]}}"#).field(),
            Some("grid.vehicle_model")
        );
        assert_eq!(err(r#"{"name":"a","base":{"speed_m_s":"fast"}}"#).field(), Some("base.speed_m_s"));
        let s = Study::from_json_str(r#"{"name":"a","grid":{"speed_m_s":[10,-1]}}"#).unwrap();
        assert_eq!(s.points().unwrap_err().field(), Some("speed_m_s"));
    }

    #[test]
    fn fields_name_the_loads_a_study_computes() {
        let study = |extra: &str| {
            Study::from_json_str(&format!(
                r#"{{"name":"a","grid":{{"speed_m_s":[10,20],"pad_stiffness_n_m2":[2e8,4e8]}}{extra}}}"#
            ))
        };
        assert_eq!(study("").unwrap().loads(), LoadSet { sleeper_displacement: false, ..LoadSet::ALL });
        let s = study(r#","fields":["peak_force_n","dynamic_factor"]"#).unwrap();
        assert_eq!(s.fields.as_deref(), Some(&["peak_force_n".to_string(), "dynamic_factor".to_string()][..]));
        assert_eq!(s.loads(), LoadSet::NONE);
        let s = study(r#","fields":["peak_pad_force_n_m"]"#).unwrap();
        assert_eq!(s.loads(), LoadSet { pad_force: true, ..LoadSet::NONE });
        // What the study's own blocks read is computed too.
        let s = study(
            r#","fields":["peak_force_n"],"choose":{"parameter":"pad_stiffness_n_m2","speed_bands_m_s":[5,40],"field":"peak_bending_moment_nm"},"map":{"field":"peak_ballast_force_n_m"}"#,
        )
        .unwrap();
        let criteria = LoadSet { bending_moment: true, pad_force: true, ballast_force: true, ..LoadSet::NONE };
        assert_eq!(s.loads(), criteria);
        let s = study(r#","fields":["peak_force_n"],"map":{"field":"peak_ballast_force_n_m"}"#).unwrap();
        assert_eq!(s.loads(), LoadSet { ballast_force: true, ..LoadSet::NONE });
        // Bad lists name the field, the value and what is allowed.
        let e = study(r#","fields":["peak_force_n","peak_moment_nm"]"#).unwrap_err();
        assert_eq!(e.field(), Some("fields[1]"));
        assert!(e.to_string().contains("peak_moment_nm") && e.to_string().contains("peak_bending_moment_nm"), "{e}");
        assert_eq!(study(r#","fields":[]"#).unwrap_err().field(), Some("fields"));
        assert_eq!(study(r#","fields":"peak_force_n""#).unwrap_err().field(), Some("fields"));
        assert_eq!(study(r#","fields":["peak_force_n","peak_force_n"]"#).unwrap_err().field(), Some("fields[1]"));
    }
}
