//! Property tests: no input makes the case and study parsers, the checks or the grid expansion
//! panic; every call returns `Ok` or `Err`. And for valid random grids, the expansion is the
//! Cartesian product of the axes, in nested-loop order (first axis slowest), each combination once.

use proptest::prelude::*;
use serde_json::{Map, Value};
use wheelflat_core::vehicle::FlatWheel;
use wheelflat_core::{Case, FlatShape, Quadrature, RailModel, SolverMethod, SupportModel, VehicleModel};
use wheelflat_sweep::study::{Study, CHOOSE_KEYS, LIMIT_KEYS, MAP_KEYS, RANGE_KEYS, STUDY_KEYS};

/// The keys of a study file and of its blocks (range, choose, limit, map), besides the case
/// parameters: the parser's own lists, so that a key added there is fuzzed here.
fn study_keys() -> Vec<&'static str> {
    let mut keys: Vec<&'static str> = [&STUDY_KEYS[..], &RANGE_KEYS, &CHOOSE_KEYS, &LIMIT_KEYS, &MAP_KEYS].concat();
    keys.sort_unstable();
    keys.dedup();
    keys
}

/// The values of every choice parameter (those whose default is a name), from the choice enums'
/// `NAMES`, with near misses (capitalised, cut short, empty). Every choice parameter of the
/// case's table must be one of these enums' (its default among its names): a new choice fails
/// here until its enum is listed.
fn choices() -> Vec<String> {
    let enums: [&[&str]; 7] = [
        &VehicleModel::NAMES,
        &FlatShape::NAMES,
        &SolverMethod::NAMES,
        &RailModel::NAMES,
        &SupportModel::NAMES,
        &FlatWheel::NAMES,
        &Quadrature::NAMES,
    ];
    let defaults = Case::default();
    let mut values: Vec<String> = Vec::new();
    for name in Case::NAMES {
        let Some(Value::String(default)) = defaults.get(name) else { continue };
        let names = enums.iter().find(|e| e.contains(&default.as_str()));
        let names =
            names.unwrap_or_else(|| panic!("the choice parameter {name} (default {default:?}) has no enum here"));
        values.extend(names.iter().map(|n| n.to_string()));
    }
    let near: Vec<String> = values.iter().flat_map(|v| [v.to_uppercase(), v[..v.len() - 1].to_string()]).collect();
    values.extend(near);
    values.push(String::new());
    values.sort();
    values.dedup();
    values
}

/// A choice's value, or a near miss.
fn choice() -> impl Strategy<Value = Value> {
    prop::sample::select(choices()).prop_map(Value::String)
}

/// Floats at the edges: the range limits, subnormals, signed zero, values that round to infinity
/// when printed with 15 digits, and the thresholds of the checks.
const EXTREME: &[f64] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    f64::MAX,
    f64::MIN,
    1.7976931348623155e308,
    -1.7976931348623155e308,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    f64::EPSILON,
    1e308,
    -1e308,
    1.7976931348623e308,
    1e-300,
    1e300,
    150.0,
    150.00000000000003,
    0.42,
    2.6389378290154264,
    4e-5,
    5e-5,
    0.06,
    0.1,
    1e4,
    1e6,
    1e7,
    4294967296.0,
    1.8446744073709552e19,
    9007199254740993.0,
];

fn name() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => prop::sample::select(Case::NAMES).prop_map(str::to_string),
        2 => prop::sample::select(study_keys()).prop_map(str::to_string),
        // Near misses: a real name with one character changed or dropped.
        1 => (prop::sample::select(Case::NAMES), any::<prop::sample::Index>(), any::<char>()).prop_map(|(n, i, c)| {
            let mut s: Vec<char> = n.chars().collect();
            let k = i.index(s.len());
            if c.is_ascii_alphanumeric() { s[k] = c } else { s.remove(k); }
            s.into_iter().collect()
        }),
        1 => "[a-z_.\\[\\]0-9]{0,12}",
    ]
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::sample::select(EXTREME),
        3 => any::<f64>().prop_filter("JSON numbers are finite", |x| x.is_finite()),
        2 => -200.0..200.0f64,
        1 => 0.0..1e-3f64,
    ]
}

fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        4 => float().prop_map(|x| serde_json::Number::from_f64(x).map(Value::Number).unwrap_or(Value::Null)),
        1 => any::<i64>().prop_map(Value::from),
        1 => any::<u64>().prop_map(Value::from),
        2 => (-5i64..20).prop_map(Value::from),
    ]
}

fn leaf() -> impl Strategy<Value = Value> {
    prop_oneof![
        1 => Just(Value::Null),
        1 => any::<bool>().prop_map(Value::Bool),
        6 => number(),
        2 => choice(),
        1 => name().prop_map(Value::String),
        1 => ".{0,8}".prop_map(Value::String),
    ]
}

/// Any JSON value, with keys drawn mostly from the real names.
fn json() -> impl Strategy<Value = Value> {
    leaf().prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec((name(), inner), 0..6).prop_map(|kv| Value::Object(kv.into_iter().collect())),
        ]
    })
}

/// An object of case parameters: mostly real names with leaf values.
fn params() -> impl Strategy<Value = Map<String, Value>> {
    let value = prop_oneof![6 => number(), 2 => choice(), 3 => leaf(), 1 => json()];
    prop::collection::vec((name(), value), 0..6).prop_map(|kv| kv.into_iter().collect())
}

/// An axis spec: a list of values, a range (possibly extreme or malformed), or anything.
fn axis_spec() -> impl Strategy<Value = Value> {
    let range = prop::collection::vec(
        (prop::sample::select(&["start", "stop", "step", "stpe"][..]), prop_oneof![4 => number(), 1 => leaf()]),
        0..4,
    )
    .prop_map(|kv| Value::Object(kv.into_iter().map(|(k, v)| (k.to_string(), v)).collect()));
    let edge = || prop::sample::select(EXTREME);
    let edge_range =
        (edge(), edge(), edge()).prop_map(|(a, b, c)| serde_json::json!({"start": a, "stop": b, "step": c}));
    let good_range =
        (float(), float(), float()).prop_map(|(a, b, c)| serde_json::json!({"start": a, "stop": b, "step": c}));
    let small_range = (-5.0..50.0f64, -5.0..50.0f64, prop_oneof![-3.0..3.0f64, Just(0.0)])
        .prop_map(|(a, b, c)| serde_json::json!({"start": a, "stop": b, "step": c}));
    prop_oneof![
        4 => prop::collection::vec(prop_oneof![4 => number(), 1 => leaf()], 0..5).prop_map(Value::Array),
        2 => range,
        2 => good_range,
        2 => edge_range,
        3 => small_range,
        1 => json(),
    ]
}

/// Something shaped like a study file, so that the parser gets past its first checks often.
fn study_like() -> impl Strategy<Value = Value> {
    let grid =
        prop::collection::vec((name(), axis_spec()), 0..4).prop_map(|kv| Value::Object(kv.into_iter().collect()));
    let zip_group =
        prop::collection::vec((name(), axis_spec()), 0..3).prop_map(|kv| Value::Object(kv.into_iter().collect()));
    let zip = prop_oneof![4 => prop::collection::vec(zip_group, 0..3).prop_map(Value::Array), 1 => json()];
    let choose = (
        prop_oneof![name().prop_map(Value::String), leaf()],
        prop_oneof![prop::collection::vec(number(), 0..5).prop_map(Value::Array), leaf()],
    )
        .prop_map(|(p, b)| serde_json::json!({"parameter": p, "speed_bands_m_s": b}));
    // A limit block and a map block: their own keys (and near misses) with numbers, names or anything.
    let block_value = || prop_oneof![4 => number(), 2 => name().prop_map(Value::String), 1 => leaf(), 1 => json()];
    let limit_key = prop_oneof![6 => prop::sample::select(&LIMIT_KEYS[..]).prop_map(str::to_string), 1 => name()];
    let limit = prop_oneof![
        6 => prop::collection::vec((limit_key, block_value()), 0..8).prop_map(|kv| Value::Object(kv.into_iter().collect())),
        1 => json(),
    ];
    let map_key = prop_oneof![6 => prop::sample::select(&MAP_KEYS[..]).prop_map(str::to_string), 1 => name()];
    let map = prop_oneof![
        6 => prop::collection::vec((map_key, block_value()), 0..5).prop_map(|kv| Value::Object(kv.into_iter().collect())),
        1 => json(),
    ];
    let study_name = prop_oneof![8 => "[a-z0-9][a-z0-9_.-]{0,7}".prop_map(Value::String), 1 => "[a-z0-9_./ -]{0,8}".prop_map(Value::String), 1 => leaf()];
    let description = prop_oneof![4 => ".{0,10}".prop_map(Value::String), 1 => leaf()];
    (
        study_name,
        prop::option::weighted(0.3, description),
        prop::option::weighted(0.7, prop_oneof![8 => params().prop_map(Value::Object), 1 => json()]),
        prop::option::weighted(0.8, grid),
        prop::option::weighted(0.4, zip),
        prop::option::weighted(0.3, prop_oneof![number(), leaf()]),
        prop::option::weighted(0.2, choose),
        prop::option::weighted(0.1, (name(), json())),
        (prop::option::weighted(0.25, limit), prop::option::weighted(0.25, map)),
    )
        .prop_map(|(name, description, base, grid, zip, max_points, choose, extra, (limit, map))| {
            let mut m = Map::new();
            m.insert("name".into(), name);
            let mut put = |k: &str, v: Option<Value>| {
                if let Some(v) = v {
                    m.insert(k.to_string(), v);
                }
            };
            put("description", description);
            put("base", base);
            put("grid", grid);
            put("zip", zip);
            put("max_points", max_points);
            put("choose", choose);
            put("limit", limit);
            put("map", map);
            if let Some((k, v)) = extra {
                m.insert(k, v);
            }
            Value::Object(m)
        })
}

/// A study that parses (a valid grid), over a random base: its points hit the range checks.
fn valid_study_random_base() -> impl Strategy<Value = Value> {
    (valid_grid(), params()).prop_map(|((mut study, _), base)| {
        study["base"] = Value::Object(base);
        study
    })
}

/// Exercises every case entry point; only panics fail.
fn exercise_case(v: &Value) {
    if let Ok(case) = Case::from_json(v) {
        let _ = case.resolve();
        let _ = case.validate();
        let _ = case.to_json();
        let _ = case.end_time_s();
    }
    let _ = Case::from_json_str(&v.to_string());
}

/// Exercises every study entry point; only panics fail.
fn exercise_study(v: Value) {
    let _ = Study::from_json_str(&v.to_string());
    let Ok(study) = Study::from_json(v) else { return };
    let n = study.count();
    assert!(n >= 1, "a parsed study has at least one point");
    if n <= 2000 {
        let all = study.points();
        // The two checks agree: the first bad point is the same error.
        assert_eq!(study.check_points().err(), all.err());
    }
    for i in [0, 1, n / 2, n - 1] {
        if i < n {
            let _ = study.point_json(i);
            if let Ok(case) = study.case(i) {
                let _ = case.resolve();
            }
        }
    }
    let _ = study.swept_names();
}

/// No regression file is written (failures found are kept below as plain tests instead).
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig { cases, max_shrink_iters: 2000, failure_persistence: None, ..ProptestConfig::default() }
}

/// Found by `arbitrary_json_never_panics_the_study`: a range value next to f64::MAX, rounded to
/// 15 digits, became infinite and `range_values` panicked ("finite").
#[test]
fn range_next_to_f64_max_does_not_panic() {
    for x in [f64::MAX, 1.7976931348623155e308, f64::MIN] {
        let v = serde_json::json!({"name": "-", "grid": {"speed_m_s": {"start": x, "stop": x, "step": 1.0}}});
        exercise_study(v.clone());
        let study = Study::from_json(v).expect("the range parses");
        assert_eq!(study.case(0).unwrap().speed_m_s, x);
        // Out of the allowed speed range: refused when the points are checked, naming the field.
        assert_eq!(study.points().unwrap_err().field(), Some("speed_m_s"));
    }
}

proptest! {
    #![proptest_config(config(10_000))]

    #[test]
    fn arbitrary_text_never_panics(text in prop_oneof![any::<String>(), "[\\[\\]{}\":, 0-9a-z_.eE+-]{0,80}"]) {
        let _ = Case::from_json_str(&text);
        let _ = Study::from_json_str(&text);
    }

    #[test]
    fn arbitrary_json_never_panics_the_case(v in prop_oneof![1 => json(), 3 => params().prop_map(Value::Object)]) {
        exercise_case(&v);
    }
}

proptest! {
    // Fewer cases: some draws are ranges of up to 1e7 values, which the parser materialises.
    #![proptest_config(config(4000))]

    #[test]
    fn arbitrary_json_never_panics_the_study(v in prop_oneof![1 => json(), 4 => study_like(), 2 => valid_study_random_base()]) {
        exercise_study(v);
    }
}

/// The f64 parameters, any of which a valid grid may sweep (the whole-number ones, such as
/// `flat_passages` and `roughness_seed`, refuse the fractions and negatives generated here).
fn numeric_names() -> Vec<&'static str> {
    let d = Case::default();
    let whole =
        |n: &str| Case::PARAMETERS.iter().any(|p| p.name == n && p.kind == wheelflat_core::ParameterKind::Integer);
    Case::NAMES.iter().copied().filter(|n| d.get(n).is_some_and(|v| v.is_number()) && !whole(n)).collect()
}

/// One axis of a valid grid: its spec and the values it must expand to.
fn valid_axis() -> impl Strategy<Value = (Value, Vec<f64>)> {
    let list = prop::collection::btree_set(-1000i32..1000, 1..5).prop_map(|set| {
        let xs: Vec<f64> = set.into_iter().map(|k| k as f64 / 8.0).collect();
        (Value::from(xs.clone()), xs)
    });
    // Integer start and step, `n + 1` values; stop sometimes falls between two grid values.
    let range =
        (-20i32..20, 1i32..6, 0usize..5, any::<bool>(), any::<bool>()).prop_map(|(start, step, n, off_grid, down)| {
            let step = if down { -step } else { step } as f64;
            let start = start as f64;
            let stop = start + n as f64 * step + if off_grid { 0.5 * step } else { 0.0 };
            let xs: Vec<f64> = (0..=n).map(|k| start + k as f64 * step).collect();
            (serde_json::json!({"start": start, "stop": stop, "step": step}), xs)
        });
    prop_oneof![list, range]
}

/// The axes a study must expand to: each axis' names, and its values at every position.
type ExpectedAxes = Vec<(Vec<String>, Vec<Vec<f64>>)>;

/// A valid grid: 1 to 3 axes on distinct parameters, and maybe one zip group of two more.
fn valid_grid() -> impl Strategy<Value = (Value, ExpectedAxes)> {
    let names = numeric_names();
    let k = names.len();
    (
        prop::sample::subsequence(names, 5..=5).prop_shuffle(),
        prop::collection::vec(valid_axis(), 1..=3),
        prop::option::of(
            (1usize..4).prop_flat_map(|len| {
                (prop::collection::vec(-100i32..100, len), prop::collection::vec(-100i32..100, len))
            }),
        ),
    )
        .prop_map(move |(names, axes, zip)| {
            assert!(k >= 5);
            let mut grid = Map::new();
            let mut expected = Vec::new();
            for ((spec, xs), n) in axes.into_iter().zip(&names) {
                grid.insert(n.to_string(), spec);
                expected.push((vec![n.to_string()], xs.into_iter().map(|x| vec![x]).collect()));
            }
            let mut study = serde_json::json!({"name": "grid", "grid": grid});
            if let Some((a, b)) = zip {
                let (na, nb) = (names[3].to_string(), names[4].to_string());
                let (a, b): (Vec<f64>, Vec<f64>) =
                    (a.iter().map(|&x| x as f64).collect(), b.iter().map(|&x| x as f64).collect());
                study["zip"] = serde_json::json!([{na.clone(): a, nb.clone(): b}]);
                expected.push((vec![na, nb], a.into_iter().zip(b).map(|(x, y)| vec![x, y]).collect()));
            }
            (study, expected)
        })
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn valid_grids_expand_to_the_cartesian_product((json, axes) in valid_grid()) {
        let study = Study::from_json(json.clone()).map_err(|e| TestCaseError::fail(format!("{json}: {e}")))?;
        let product: usize = axes.iter().map(|(_, v)| v.len()).product();
        prop_assert_eq!(study.count(), product, "{}", json);
        // The expected points in nested-loop order, the first axis slowest.
        let mut expected: Vec<Vec<(String, f64)>> = vec![vec![]];
        for (names, positions) in &axes {
            expected = expected
                .into_iter()
                .flat_map(|prefix| positions.iter().map(move |vals| {
                    let mut p = prefix.clone();
                    p.extend(names.iter().cloned().zip(vals.iter().copied()));
                    p
                }))
                .collect();
        }
        prop_assert_eq!(expected.len(), product);
        let mut seen = std::collections::BTreeSet::new();
        for (i, want) in expected.iter().enumerate() {
            let point = study.point_json(i);
            prop_assert_eq!(&point, &study.point_json(i), "point_json({}) is not deterministic", i);
            let got: Vec<(String, f64)> = want
                .iter()
                .map(|(n, _)| (n.clone(), point.get(n).and_then(Value::as_f64).unwrap_or(f64::NAN)))
                .collect();
            prop_assert_eq!(&got, want, "point {} of {}", i, json);
            // Only the swept names, nothing else (the base is empty).
            prop_assert_eq!(point.len(), want.len());
            let key: Vec<u64> = got.iter().map(|(_, x)| x.to_bits()).collect();
            prop_assert!(seen.insert(key), "point {} repeats a combination", i);
            let case = study.case(i).map_err(|e| TestCaseError::fail(e.to_string()))?;
            for (n, x) in want {
                prop_assert_eq!(case.get(n).and_then(|v| v.as_f64()), Some(*x));
            }
        }
        prop_assert_eq!(seen.len(), product);
    }
}
