//! Bad input through the binary: every bad case file, study file or flag is refused before any
//! work starts, with one message on stderr that names the file, the field and what is allowed,
//! exit code 2, nothing on stdout, and no output file anywhere.
//!
//! Table-driven: each row is the input (file content and arguments), the field name that must
//! appear in stderr, and optionally another substring (a value, "did you mean", "line 3").

use std::path::{Path, PathBuf};
use std::process::Command;

/// What a row writes and runs. In `args`, `{file}` is the input file written from `content`,
/// `{out}` is `<tmp>/out` and `{tmp}` is the row's temporary folder.
struct Row {
    id: &'static str,
    /// The input file's content, or None to write no file.
    content: Option<&'static str>,
    /// The input file's name in the temporary folder.
    file_name: &'static str,
    args: Vec<&'static str>,
    /// Must appear in stderr (placeholders allowed).
    field: &'static str,
    /// Must also appear in stderr, if given.
    also: Option<&'static str>,
    /// Whether stderr must name the input file.
    names_file: bool,
}

const SIMULATE: &[&str] = &["simulate", "{file}", "--out", "{out}", "--json"];
const SWEEP: &[&str] = &["sweep", "{file}", "--out", "{out}", "--quiet"];
/// A valid, one-point, short study: rows that break only a flag use it, so that a flag that is not
/// checked shows as a computed run with outputs.
const GOOD_STUDY: &str =
    r#"{"name": "good", "base": {"duration_s": 0.15, "flat_passages": 1}, "grid": {"speed_m_s": [20]}}"#;
/// A valid, short case.
const GOOD_CASE: &str = r#"{"duration_s": 0.15, "speed_m_s": 20}"#;

fn case(id: &'static str, content: &'static str, field: &'static str, also: Option<&'static str>) -> Row {
    Row { id, content: Some(content), file_name: "case.json", args: SIMULATE.to_vec(), field, also, names_file: true }
}

fn study(id: &'static str, content: &'static str, field: &'static str, also: Option<&'static str>) -> Row {
    Row { id, content: Some(content), file_name: "study.json", args: SWEEP.to_vec(), field, also, names_file: true }
}

/// A sweep of the good study with these arguments instead of the usual ones after the file.
fn flag(id: &'static str, extra: &[&'static str], field: &'static str, also: Option<&'static str>) -> Row {
    let mut args = SWEEP.to_vec();
    args.extend_from_slice(extra);
    Row { id, content: Some(GOOD_STUDY), file_name: "study.json", args, field, also, names_file: false }
}

fn rows() -> Vec<Row> {
    let mut rows = vec![
        // ---- case files: numbers out of range -------------------------------------------------
        case("negative speed", r#"{"speed_m_s": -15}"#, "`speed_m_s`", Some("-15")),
        case("zero speed", r#"{"speed_m_s": 0}"#, "`speed_m_s`", Some("above 0")),
        case("negative zero speed", r#"{"speed_m_s": -0.0}"#, "`speed_m_s`", Some("above 0")),
        case("speed above 150 m/s", r#"{"speed_m_s": 200}"#, "`speed_m_s`", Some("(0, 150]")),
        case("speed 1e308", r#"{"speed_m_s": 1e308}"#, "`speed_m_s`", Some("(0, 150]")),
        case("negative static load", r#"{"static_load_n": -100000}"#, "`static_load_n`", Some("above 0")),
        case(
            "load too small for the default body mass",
            r#"{"static_load_n": 1000}"#,
            "`static_load_n`",
            Some("body_mass_kg"),
        ),
        case("zero wheel mass", r#"{"wheel_mass_kg": 0}"#, "`wheel_mass_kg`", Some("above 0")),
        case("negative body mass", r#"{"body_mass_kg": -1}"#, "`body_mass_kg`", Some("-1")),
        case(
            "negative suspension stiffness",
            r#"{"suspension_stiffness_n_m": -1.37e6}"#,
            "`suspension_stiffness_n_m`",
            None,
        ),
        case(
            "negative suspension damping",
            r#"{"suspension_damping_n_s_m": -1}"#,
            "`suspension_damping_n_s_m`",
            Some("0 or above"),
        ),
        case("zero wheel radius", r#"{"wheel_radius_m": 0}"#, "`wheel_radius_m`", Some("above 0")),
        case("zero pad stiffness", r#"{"pad_stiffness_n_m2": 0}"#, "`pad_stiffness_n_m2`", Some("above 0")),
        case("negative ballast stiffness", r#"{"ballast_stiffness_n_m2": -2.57e8}"#, "`ballast_stiffness_n_m2`", None),
        case("negative rail mass", r#"{"rail_mass_kg_m": -56}"#, "`rail_mass_kg_m`", None),
        case("unknown rail model", r#"{"rail_model": "rayleigh"}"#, "`rail_model`", Some("\"timoshenko\"")),
        case(
            "zero shear modulus",
            r#"{"rail_model": "timoshenko", "rail_shear_modulus_pa": 0}"#,
            "`rail_shear_modulus_pa`",
            Some("above 0"),
        ),
        case("negative shear coefficient", r#"{"rail_shear_coefficient": -0.4}"#, "`rail_shear_coefficient`", None),
        case(
            "zero rail density",
            r#"{"rail_model": "timoshenko", "rail_density_kg_m3": 0}"#,
            "`rail_density_kg_m3`",
            None,
        ),
        case("zero Young's modulus", r#"{"rail_youngs_modulus_pa": 0}"#, "`rail_youngs_modulus_pa`", None),
        case("negative Hertz constant", r#"{"hertz_constant_n_m1_5": -8.4e10}"#, "`hertz_constant_n_m1_5`", None),
        case("negative pad damping", r#"{"pad_damping_n_s_m2": -9e4}"#, "`pad_damping_n_s_m2`", Some("0 or above")),
        case(
            "no track damping at all",
            r#"{"pad_damping_n_s_m2": 0, "ballast_damping_n_s_m2": 0}"#,
            "`pad_damping_n_s_m2`",
            Some("cannot both be 0"),
        ),
        // ---- case files: the flat --------------------------------------------------------------
        case(
            "flat depth equal to the radius",
            r#"{"flat_depth_m": 0.42}"#,
            "`flat_depth_m`",
            Some("below the wheel radius"),
        ),
        case("flat depth above the radius", r#"{"flat_depth_m": 1.0}"#, "`flat_depth_m`", Some("0.42")),
        case("zero flat depth", r#"{"flat_depth_m": 0}"#, "`flat_depth_m`", Some("above 0")),
        case(
            "flat longer than the circumference",
            r#"{"flat_length_m": 2.7}"#,
            "`flat_length_m`",
            Some("circumference"),
        ),
        case(
            "flat as long as the circumference",
            r#"{"flat_length_m": 2.6389378290154264}"#,
            "`flat_length_m`",
            Some("circumference"),
        ),
        case(
            "fresh flat with an inconsistent depth",
            r#"{"flat_shape": "fresh", "flat_length_m": 0.072, "flat_depth_m": 0.0006}"#,
            "`flat_depth_m`",
            Some("R − sqrt(R² − l²)"),
        ),
        case(
            "fresh flat longer than the diameter",
            r#"{"flat_shape": "fresh", "flat_length_m": 0.9}"#,
            "`flat_length_m`",
            Some("diameter"),
        ),
        case("negative first flat time", r#"{"first_flat_time_s": -0.1}"#, "`first_flat_time_s`", Some("0 or above")),
        case(
            "first flat after the end",
            r#"{"first_flat_time_s": 2.0, "duration_s": 1.5}"#,
            "`duration_s`",
            Some("first_flat_time_s"),
        ),
        case(
            "no flat, first passage after the end",
            r#"{"flat_shape": "none", "first_flat_time_s": 0.5, "duration_s": 0.2}"#,
            "`duration_s`",
            Some("crosses"),
        ),
        case(
            "f_max not a multiple of df",
            r#"{"green_frequency_step_hz": 3}"#,
            "`green_frequency_step_hz`",
            Some("whole number"),
        ),
        case(
            "Green's function too costly",
            r#"{"green_frequency_step_hz": 0.1, "green_horizon_s": 0.5, "time_step_s": 2e-5, "green_max_frequency_hz": 10000}"#,
            "`green_frequency_step_hz`",
            Some("at most"),
        ),
        // ---- case files: the numerics ----------------------------------------------------------
        case("time step equal to the horizon", r#"{"time_step_s": 0.06}"#, "`time_step_s`", Some("green_horizon_s")),
        case(
            "time step above the horizon",
            r#"{"time_step_s": 0.1, "green_horizon_s": 0.06}"#,
            "`time_step_s`",
            Some("green_horizon_s"),
        ),
        case(
            "time step too coarse for the frequency range (the product rule samples the kernel)",
            r#"{"time_step_s": 6e-5, "green_max_frequency_hz": 10000, "time_quadrature": "product"}"#,
            "`time_step_s`",
            Some("1/(2·green_max_frequency_hz)"),
        ),
        case(
            "unknown time quadrature",
            r#"{"time_quadrature": "simpson"}"#,
            "`time_quadrature`",
            Some(r#""corrected", "product""#),
        ),
        case(
            "horizon equal to 1/df",
            r#"{"green_horizon_s": 0.1, "green_frequency_step_hz": 10}"#,
            "`green_horizon_s`",
            Some("1/green_frequency_step_hz"),
        ),
        case(
            "horizon above 1/df",
            r#"{"green_horizon_s": 0.5, "green_frequency_step_hz": 10}"#,
            "`green_horizon_s`",
            Some("period"),
        ),
        case(
            "frequency step above the maximum",
            r#"{"green_frequency_step_hz": 20000}"#,
            "`green_frequency_step_hz`",
            Some("green_max_frequency_hz"),
        ),
        case(
            "too many frequencies",
            r#"{"green_frequency_step_hz": 0.001, "green_horizon_s": 0.06}"#,
            "`green_frequency_step_hz`",
            Some("1e6"),
        ),
        case("too many time steps", r#"{"time_step_s": 1e-9}"#, "`time_step_s`", Some("steps")),
        case(
            "time step too coarse for the flat",
            r#"{"speed_m_s": 150, "time_step_s": 5e-5, "flat_length_m": 0.02}"#,
            "`time_step_s`",
            Some("tenth of the flat"),
        ),
        case("negative duration", r#"{"duration_s": -1}"#, "`duration_s`", Some("above 0")),
        case("zero flat passages", r#"{"flat_passages": 0}"#, "`flat_passages`", Some("whole number")),
        case("fractional flat passages", r#"{"flat_passages": 2.5}"#, "`flat_passages`", Some("2.5")),
        case("flat passages as text", r#"{"flat_passages": "four"}"#, "`flat_passages`", Some("whole number")),
        // ---- case files: types and names -------------------------------------------------------
        case("speed as a string", r#"{"speed_m_s": "fast"}"#, "`speed_m_s`", Some("expected a number")),
        case("NaN as a string", r#"{"speed_m_s": "NaN"}"#, "`speed_m_s`", Some("expected a number")),
        case("mass as a boolean", r#"{"wheel_mass_kg": true}"#, "`wheel_mass_kg`", Some("expected a number")),
        case(
            "stiffness as a list",
            r#"{"pad_stiffness_n_m2": [4e8]}"#,
            "`pad_stiffness_n_m2`",
            Some("expected a number"),
        ),
        case("body mass as a string", r#"{"body_mass_kg": "heavy"}"#, "`body_mass_kg`", Some("or null")),
        case("number for vehicle_model", r#"{"vehicle_model": 1}"#, "`vehicle_model`", Some(r#""wheel_only""#)),
        case(
            "unknown vehicle_model",
            r#"{"vehicle_model": "trolley"}"#,
            "`vehicle_model`",
            Some(r#"expected one of "vehicle", "wheel_only", "bogie""#),
        ),
        case("unknown flat_shape", r#"{"flat_shape": "square"}"#, "`flat_shape`", Some(r#""rounded""#)),
        case("unknown solver_method", r#"{"solver_method": "quick"}"#, "`solver_method`", Some(r#""literal""#)),
        case(
            "misspelt parameter",
            r#"{"pad_stifness_n_m2": 4e8}"#,
            "`pad_stifness_n_m2`",
            Some("did you mean `pad_stiffness_n_m2`?"),
        ),
        case("misspelt speed", r#"{"sped_m_s": 15}"#, "`sped_m_s`", Some("did you mean `speed_m_s`?")),
        case("unknown parameter", r#"{"colour": "red"}"#, "unknown parameter `colour`", None),
        // ---- case files: not JSON, not an object -----------------------------------------------
        case("number out of range (1e400)", r#"{"speed_m_s": 1e400}"#, "JSON syntax error", Some("line 1, column")),
        case("NaN literal", r#"{"speed_m_s": NaN}"#, "JSON syntax error", Some("line 1, column")),
        case(
            "trailing comma",
            "{\n  \"speed_m_s\": 15,\n  \"flat_length_m\": 0.072,\n}\n",
            "JSON syntax error",
            Some("line 4"),
        ),
        case(
            "missing comma",
            "{\n  \"speed_m_s\": 15\n  \"flat_length_m\": 0.072\n}\n",
            "JSON syntax error",
            Some("line 3, column 3"),
        ),
        case("unterminated object", "{\n  \"speed_m_s\": 15\n", "JSON syntax error", Some("line 3")),
        case("empty file", "", "JSON syntax error", Some("line 1, column 0")),
        case("a list, not an object", "[1, 2]", "expected a JSON object", None),
        case("a number, not an object", "15", "expected a JSON object", None),
        // ---- other commands and files ----------------------------------------------------------
        Row {
            id: "green: bad case",
            content: Some(r#"{"rail_mass_kg_m": -56}"#),
            file_name: "case.json",
            args: vec!["green", "{file}", "--out", "{out}"],
            field: "`rail_mass_kg_m`",
            also: None,
            names_file: true,
        },
        Row {
            id: "simulate: missing case file",
            content: None,
            file_name: "missing.json",
            args: SIMULATE.to_vec(),
            field: "missing.json",
            also: Some("cannot read"),
            names_file: true,
        },
        Row {
            id: "simulate: unwritable output folder (under a file)",
            content: Some(GOOD_CASE),
            file_name: "case.json",
            args: vec!["simulate", "{file}", "--out", "{tmp}/afile/sub", "--json"],
            field: "{tmp}/afile/sub",
            also: Some("not writable"),
            names_file: false,
        },
        Row {
            id: "simulate: output folder is a file",
            content: Some(GOOD_CASE),
            file_name: "case.json",
            args: vec!["simulate", "{file}", "--out", "{tmp}/afile"],
            field: "{tmp}/afile",
            also: Some("not writable"),
            names_file: false,
        },
        // ---- study files -----------------------------------------------------------------------
        study("study: missing name", r#"{"grid": {"speed_m_s": [10]}}"#, "`name`", Some("non-empty string")),
        study("study: empty name", r#"{"name": "", "grid": {"speed_m_s": [10]}}"#, "`name`", Some("non-empty string")),
        study(
            "study: name as a number",
            r#"{"name": 7, "grid": {"speed_m_s": [10]}}"#,
            "`name`",
            Some("non-empty string"),
        ),
        study("study: name with a slash", r#"{"name": "a/b", "grid": {"speed_m_s": [10]}}"#, "`name`", Some("folder")),
        study("study: empty axis", r#"{"name": "a", "grid": {"speed_m_s": []}}"#, "`grid.speed_m_s`", Some("empty")),
        study(
            "study: zero step",
            r#"{"name": "a", "grid": {"speed_m_s": {"start": 1, "stop": 5, "step": 0}}}"#,
            "`grid.speed_m_s.step`",
            Some("must not be 0"),
        ),
        study(
            "study: wrong-sign step",
            r#"{"name": "a", "grid": {"speed_m_s": {"start": 1, "stop": 5, "step": -1}}}"#,
            "`grid.speed_m_s.step`",
            Some("wrong sign"),
        ),
        study(
            "study: missing step",
            r#"{"name": "a", "grid": {"speed_m_s": {"start": 1, "stop": 5}}}"#,
            "`grid.speed_m_s.step`",
            Some("expected a finite number"),
        ),
        study(
            "study: start as a string",
            r#"{"name": "a", "grid": {"speed_m_s": {"start": "1", "stop": 5, "step": 1}}}"#,
            "`grid.speed_m_s.start`",
            Some("expected a finite number"),
        ),
        study(
            "study: unknown range key",
            r#"{"name": "a", "grid": {"speed_m_s": {"start": 1, "stop": 5, "step": 1, "stpe": 2}}}"#,
            "`grid.speed_m_s.stpe`",
            Some("start, stop and step"),
        ),
        study(
            "study: range with too many values",
            r#"{"name": "a", "grid": {"speed_m_s": {"start": 1, "stop": 1e300, "step": 1e-300}}}"#,
            "`grid.speed_m_s.step`",
            Some("more values"),
        ),
        study(
            "study: axis not a list",
            r#"{"name": "a", "grid": {"speed_m_s": 10}}"#,
            "`grid.speed_m_s`",
            Some("list of values"),
        ),
        study(
            "study: unknown grid name",
            r#"{"name": "a", "grid": {"sped_m_s": [10]}}"#,
            "`sped_m_s`",
            Some("did you mean `speed_m_s`?"),
        ),
        study(
            "study: grid over max_points",
            r#"{"name": "a", "max_points": 10, "grid": {"speed_m_s": {"start": 1, "stop": 40, "step": 0.5}}}"#,
            "`max_points`",
            Some("79 points"),
        ),
        study(
            "study: max_points 0",
            r#"{"name": "a", "max_points": 0, "grid": {"speed_m_s": [10]}}"#,
            "`max_points`",
            Some("at least 1"),
        ),
        study(
            "study: zip lists of unequal length",
            r#"{"name": "a", "zip": [{"flat_length_m": [0.072, 0.12], "flat_depth_m": [0.0006]}]}"#,
            "`zip[0].flat_depth_m`",
            Some("= [0.0006]: has 1 values, but every list of a zip group must have the same length"),
        ),
        study("study: empty zip group", r#"{"name": "a", "zip": [{}]}"#, "`zip[0]`", Some("empty")),
        study(
            "study: zip not a list",
            r#"{"name": "a", "zip": {"speed_m_s": [1, 2]}}"#,
            "`zip`",
            Some("list of objects"),
        ),
        study("study: grid not an object", r#"{"name": "a", "grid": [10, 20]}"#, "`grid`", Some("expected an object")),
        study(
            "study: speed -1 in a list",
            r#"{"name": "a", "grid": {"speed_m_s": [10, -1, 20]}}"#,
            "`speed_m_s`",
            Some("grid point 1"),
        ),
        study(
            "study: zip value out of range",
            r#"{"name": "a", "zip": [{"flat_length_m": [0.072, 0.12], "flat_depth_m": [0.0006, 0.5]}]}"#,
            "`flat_depth_m`",
            Some("grid point 1"),
        ),
        study(
            "study: time step too coarse at one point",
            r#"{"name": "a", "base": {"time_quadrature": "product"}, "grid": {"time_step_s": [4e-5, 1e-4]}}"#,
            "`time_step_s`",
            Some("1/(2·green_max_frequency_hz)"),
        ),
        study(
            "study: string in a speed list",
            r#"{"name": "a", "grid": {"speed_m_s": [10, "x"]}}"#,
            "`grid.speed_m_s`",
            Some("expected a number"),
        ),
        study(
            "study: unknown enum value in a grid",
            r#"{"name": "a", "grid": {"vehicle_model": ["vehicle", "trolley"]}}"#,
            "`grid.vehicle_model`",
            Some(r#""trolley""#),
        ),
        study(
            "study: swept twice",
            r#"{"name": "a", "grid": {"speed_m_s": [10]}, "zip": [{"speed_m_s": [5]}]}"#,
            "`speed_m_s`",
            Some("swept twice"),
        ),
        study("study: base out of range", r#"{"name": "a", "base": {"speed_m_s": -5}}"#, "`speed_m_s`", Some("-5")),
        study(
            "study: base of the wrong type",
            r#"{"name": "a", "base": {"speed_m_s": "x"}}"#,
            "`base.speed_m_s`",
            Some("expected a number"),
        ),
        study(
            "study: unknown base parameter",
            r#"{"name": "a", "base": {"sped_m_s": 5}}"#,
            "`sped_m_s`",
            Some("did you mean `speed_m_s`?"),
        ),
        study("study: base not an object", r#"{"name": "a", "base": [1]}"#, "`base`", Some("expected an object")),
        study(
            "study: unknown top-level key",
            r#"{"name": "a", "gird": {"speed_m_s": [10]}}"#,
            "`gird`",
            Some("did you mean `grid`?"),
        ),
        study(
            "study: misspelt max_points",
            r#"{"name": "a", "max_point": 5, "grid": {"speed_m_s": [10]}}"#,
            "`max_point`",
            Some("did you mean `max_points`?"),
        ),
        study(
            "study: null range start",
            r#"{"name": "a", "grid": {"speed_m_s": {"start": null, "stop": 5, "step": 1}}}"#,
            "`grid.speed_m_s.start`",
            Some("null"),
        ),
        study("study: null base", r#"{"name": "a", "base": null}"#, "`base`", Some("null")),
        study(
            "study: choose an unswept parameter",
            r#"{"name": "a", "grid": {"speed_m_s": [10]}, "choose": {"parameter": "pad_stiffness_n_m2", "speed_bands_m_s": [5, 10]}}"#,
            "`choose.parameter`",
            Some("swept parameter"),
        ),
        study(
            "study: decreasing speed bands",
            r#"{"name": "a", "grid": {"speed_m_s": [10]}, "choose": {"parameter": "speed_m_s", "speed_bands_m_s": [10, 5]}}"#,
            "`choose.speed_bands_m_s`",
            Some("increasing"),
        ),
        study(
            "study: choose by a field that is not a summary field",
            r#"{"name": "a", "grid": {"speed_m_s": [10]}, "choose": {"parameter": "speed_m_s", "speed_bands_m_s": [5, 10], "field": "peak_pad_force"}}"#,
            "`choose.field`",
            Some("peak_pad_force_n_m"),
        ),
        study(
            "study: the second of a list of choices is bad",
            r#"{"name": "a", "grid": {"speed_m_s": [10]}, "choose": [{"parameter": "speed_m_s", "speed_bands_m_s": [5, 10]}, {"parameter": "speed_m_s", "speed_bands_m_s": [5]}]}"#,
            "`choose[1].speed_bands_m_s`",
            Some("increasing"),
        ),
        study(
            "study: an empty list of choices",
            r#"{"name": "a", "grid": {"speed_m_s": [10]}, "choose": []}"#,
            "`choose`",
            Some("non-empty list"),
        ),
        study(
            "study: JSON syntax error",
            "{\n  \"name\": \"a\",\n  \"grid\": {\"speed_m_s\": [10,]}\n}\n",
            "JSON syntax error",
            Some("line 3"),
        ),
        study("study: not an object", "[1]", "expected a JSON object", None),
        // ---- numbers in messages as JSON writes them, not 300 digits ------------------------------
        study(
            "study: a range from 1e-300 the wrong way",
            r#"{"name": "a", "grid": {"speed_m_s": {"start": 1e-300, "stop": -1, "step": 1}}}"#,
            "grid.speed_m_s.step",
            Some("from start = 1e-300 towards stop = -1.0"),
        ),
        study(
            "study: a limit from 1e-300 to below it",
            r#"{"name": "a", "grid": {"static_load_n": [44000]}, "limit": {"parameter": "speed_m_s", "from": 1e-300, "to": -1, "resolution": 0.5, "tolerance": 0.05, "field": "peak_force_n", "threshold": 350000}}"#,
            "limit.to",
            Some("must be above limit.from = 1e-300"),
        ),
        study(
            "study: a range of 1e300 values counted short",
            r#"{"name": "a", "grid": {"speed_m_s": {"start": 0, "stop": 1e300, "step": 1}}}"#,
            "`grid.speed_m_s.step`",
            Some("gives 1e+300 values: more values than a study may have"),
        ),
        // ---- green: its cost bounded as a sweep's moving Green's function is -----------------------
        Row {
            id: "green: a frequency step so fine its samples would take 45 minutes",
            content: Some(r#"{"green_frequency_step_hz": 0.1}"#),
            file_name: "case.json",
            args: vec!["green", "{file}", "--out", "{out}"],
            field: "`green_frequency_step_hz` = 0.1",
            also: Some("4.50e10 products, more than the 1.6e8 allowed: give a frequency step of at least 2.0 Hz"),
            names_file: true,
        },
        Row {
            id: "green: --bay-position-m 1e-300 on a continuous track",
            content: Some(GOOD_CASE),
            file_name: "case.json",
            args: vec!["green", "{file}", "--out", "{out}", "--bay-position-m", "1e-300"],
            field: "--bay-position-m 1e-300",
            also: Some("only for a case with support = \"discrete\""),
            names_file: false,
        },
        Row {
            id: "green: --bay-position-m -1e-300 on sleepers",
            content: Some(r#"{"support": "discrete"}"#),
            file_name: "case.json",
            args: vec!["green", "{file}", "--out", "{out}", "--bay-position-m=-1e-300"],
            field: "--bay-position-m -1e-300",
            also: Some("must be in [0, sleeper_spacing_m) = [0, 0.6) m"),
            names_file: false,
        },
        // ---- flags -----------------------------------------------------------------------------
        flag("--threads 0", &["--threads", "0"], "--threads 0", Some("at least 1")),
        flag("--threads x", &["--threads", "x"], "--threads", Some("invalid value 'x'")),
        flag("--shard 3/3", &["--shard", "3/3"], "--shard 3/3", Some("0 ≤ K < N")),
        flag("--shard 0/0", &["--shard", "0/0"], "--shard 0/0", Some("N ≥ 1")),
        flag("--shard x", &["--shard", "x"], "--shard x", Some("K/N")),
        flag("--shard 1/x", &["--shard", "1/x"], "--shard 1/x", Some("K/N")),
        flag("--shard -1/3", &["--shard=-1/3"], "--shard -1/3", Some("K/N")),
        flag("misspelt flag", &["--thread", "2"], "--thread", Some("--threads")),
        Row {
            id: "sweep: unwritable output folder (under a file)",
            content: Some(GOOD_STUDY),
            file_name: "study.json",
            args: vec!["sweep", "{file}", "--out", "{tmp}/afile/sub", "--quiet"],
            field: "{tmp}/afile/sub",
            also: Some("not writable"),
            names_file: true,
        },
        Row {
            id: "sweep: output folder is a file",
            content: Some(GOOD_STUDY),
            file_name: "study.json",
            args: vec!["sweep", "{file}", "--out", "{tmp}/afile", "--quiet"],
            field: "{tmp}/afile",
            also: Some("not writable"),
            names_file: true,
        },
        Row {
            id: "sweep: missing study file",
            content: None,
            file_name: "nofile.json",
            args: SWEEP.to_vec(),
            field: "nofile.json",
            also: Some("cannot read"),
            names_file: true,
        },
        Row {
            id: "simulate: missing case argument",
            content: None,
            file_name: "unused.json",
            args: vec!["simulate", "--out", "{out}"],
            field: "<CASE>",
            also: Some("required"),
            names_file: false,
        },
    ];
    // The same bad case without --json: still nothing on stdout.
    let mut plain = case("negative speed, without --json", r#"{"speed_m_s": -1}"#, "`speed_m_s`", Some("-1"));
    plain.args.retain(|a| *a != "--json");
    rows.push(plain);
    rows
}

fn fill(s: &str, tmp: &Path, file: &Path) -> String {
    s.replace("{file}", &file.display().to_string())
        .replace("{out}", &tmp.join("out").display().to_string())
        .replace("{tmp}", &tmp.display().to_string())
}

/// Every file (not folder) under `dir`, recursively; none if it does not exist.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return found };
    for entry in entries.flatten() {
        let path = entry.path();
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            found.extend(files_under(&path));
        } else {
            found.push(path);
        }
    }
    found
}

/// Runs one row; returns what is wrong with the outcome, if anything.
fn check(row: &Row) -> Result<(), String> {
    let tmp = tempfile::TempDir::new().expect("temporary folder");
    let tmp = tmp.path();
    let file = tmp.join(row.file_name);
    if let Some(content) = row.content {
        std::fs::write(&file, content).expect("write the input");
    }
    // A regular file, to put unwritable output folders under.
    let afile = tmp.join("afile");
    std::fs::write(&afile, "not a folder").expect("write afile");
    let inputs = [file.clone(), afile.clone()];
    let args: Vec<String> = row.args.iter().map(|a| fill(a, tmp, &file)).collect();
    // Run inside the temporary folder, so that a default output folder (results/…) would show too.
    let out =
        Command::new(env!("CARGO_BIN_EXE_wheelflat")).args(&args).current_dir(tmp).output().expect("run wheelflat");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let mut problems = Vec::new();
    if out.status.code() != Some(2) {
        problems.push(format!("exit status {:?}, expected 2", out.status));
    }
    if stderr.contains("panicked") {
        problems.push("it panicked".to_string());
    }
    let field = fill(row.field, tmp, &file);
    if !stderr.contains(&field) {
        problems.push(format!("stderr does not name {field:?}"));
    }
    if let Some(also) = row.also {
        let also = fill(also, tmp, &file);
        if !stderr.contains(&also) {
            problems.push(format!("stderr does not contain {also:?}"));
        }
    }
    if row.names_file && !stderr.contains(row.file_name) {
        problems.push(format!("stderr does not name the file {:?}", row.file_name));
    }
    // One message: one line that says error (clap adds a usage hint below its own).
    let error_lines = stderr.lines().filter(|l| l.contains("error")).count();
    if error_lines != 1 {
        problems.push(format!("{error_lines} error lines on stderr, expected 1"));
    }
    if !stdout.trim().is_empty() {
        problems.push(format!("stdout is not empty: {stdout:?}"));
    }
    let written: Vec<PathBuf> = files_under(tmp).into_iter().filter(|p| !inputs.contains(p)).collect();
    if !written.is_empty() {
        problems.push(format!("files were written: {written:?}"));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{}: wheelflat {}\n    {}\n    stderr: {}",
            row.id,
            args.join(" "),
            problems.join("\n    "),
            stderr.trim()
        ))
    }
}

#[test]
fn every_bad_input_is_refused_with_one_clear_message_and_no_output() {
    let rows = rows();
    assert!(rows.len() >= 30, "only {} rows", rows.len());
    let mut ids = std::collections::HashSet::new();
    for r in &rows {
        assert!(ids.insert(r.id), "duplicate row id {:?}", r.id);
    }
    // The binary starts in milliseconds on these: run the rows on a few threads anyway.
    let results: Vec<Result<(), String>> = std::thread::scope(|s| {
        let chunks: Vec<&[Row]> = rows.chunks(rows.len().div_ceil(8)).collect();
        let handles: Vec<_> =
            chunks.into_iter().map(|c| s.spawn(move || c.iter().map(check).collect::<Vec<_>>())).collect();
        handles.into_iter().flat_map(|h| h.join().expect("a checker thread")).collect()
    });
    let failures: Vec<&String> = results.iter().filter_map(|r| r.as_ref().err()).collect();
    assert!(
        failures.is_empty(),
        "{} of {} rows failed:\n\n{}",
        failures.len(),
        rows.len(),
        failures.iter().map(|s| s.as_str()).collect::<Vec<_>>().join("\n\n")
    );
    eprintln!("{} bad inputs refused as required", rows.len());
}

/// The harness itself: the good inputs that the flag rows start from do run and do write files,
/// so an unchecked flag would show as written files (and exit 0), not pass unnoticed.
#[test]
fn the_good_inputs_of_the_flag_rows_do_run() {
    let tmp = tempfile::TempDir::new().expect("temporary folder");
    let dir = tmp.path();
    std::fs::write(dir.join("study.json"), GOOD_STUDY).unwrap();
    std::fs::write(dir.join("case.json"), GOOD_CASE).unwrap();
    for (args, expect) in [
        (vec!["sweep", "study.json", "--out", "sweep", "--quiet", "--threads", "1"], "sweep/peaks.parquet"),
        (vec!["simulate", "case.json", "--out", "case", "--json"], "case/summary.json"),
    ] {
        let out =
            Command::new(env!("CARGO_BIN_EXE_wheelflat")).args(&args).current_dir(dir).output().expect("run wheelflat");
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(dir.join(expect).is_file(), "{args:?} did not write {expect}");
    }
}
