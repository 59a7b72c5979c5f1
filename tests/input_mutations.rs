//! Bad input of the other files (issue 21 item 7): valid fit configurations, campaign files, plan
//! files and the inputs of `rangefit stability` (a fit or group result, a `--compare` table) are
//! mutated at random — bytes edited, the file cut short, a value replaced by one of another type, a
//! line deleted or written twice, table cells moved or dropped — and each loader must return, never
//! panic, and when it fails its message must name the file.
//!
//! `tests/input_errors.rs` does the same for shot, facility and measurement files. Here each kind
//! gets [`CASES`] cases from the fixed [`SEED`], so every run tries the same files; a failure is
//! shrunk to the seed file's index and a short list of mutations, and kept in
//! `input_mutations.proptest-regressions` beside this file (proptest's default, as for
//! `properties.rs`).

mod common;
use common::assert_has;

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rangefit::analysis::stability::compare::{compare, load_table, parse_table, CompareRow};
use rangefit::analysis::stability::{analyse, AnalysisSettings};
use rangefit::app::stability::load_source;
use rangefit::campaign::Campaign;
use rangefit::fit::config::FitConfig;
use rangefit::fit::result::group::Uncertainty;
use rangefit::fit::studies::select::load_config;
use rangefit::plan::load_plan;
use std::fmt::Display;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Cases per file kind (the issue asks for at least 10 000).
const CASES: u32 = 10_000;
/// Seed of every property's random source (issue 21, item 7): the same cases on every run.
const SEED: u64 = 0x21_07;
/// Most mutations applied to one file, one after the other.
const MAX_MUTATIONS: usize = 4;
/// Most byte edits of one [`Mutation::Bytes`].
const MAX_BYTE_EDITS: usize = 8;
/// Entries kept of a result file's long arrays (stations, history, members) in its seed: the
/// loaders read every field, and a short file makes each case cheap.
const KEEP: usize = 3;

/// A mutated fit configuration.
const FIT_FILE: &str = "mutated.fit.toml";
/// A mutated campaign file.
const CAMPAIGN_FILE: &str = "mutated.campaign.toml";
/// A mutated plan file.
const PLAN_FILE: &str = "mutated.plan.toml";
/// A mutated fit result.
const FIT_RESULT_FILE: &str = "mutated.fit.json";
/// A mutated group fit result.
const GROUP_RESULT_FILE: &str = "mutated.group.json";
/// A mutated `--compare` table.
const TABLE_FILE: &str = "mutated.csv";

/// A fit configuration with every table (the file fields of `fit::config`).
const FULL_FIT_CONFIG: &str = r#"
mach_ref = 2.5
[terms]
CA = ["a0", "a2", "m1"]
CN = ["a1"]
Cm = ["a1", "a3"]
Cmqs = ["a0", "a2"]
[fixed]
"Clp.a0" = -0.02
"Cl0.a0" = 0.0
[bounds]
"Cm.a1" = [-5.0, 0.0]
"CA.a0" = [0.5, 3.0]
[[constraint]]
terms = { "Cmqs.a0" = 1.0, "Cmqs.a2" = 0.0305 }
le = 0.0
[initial]
p_rad_s = 1423.0
roll_deg = 0.0
[settings]
max_iterations = 200
integrator_tolerance = 1e-8
outlier_sigma = 4.0
reject_outliers = true
max_rejected_fraction = 0.1
start_candidates = 4
stage1_iterations = 8
race_starts = false
fit_roll = true
correlation_threshold = 0.98
chi2_tolerance = 1e-6
time_limit_s = 60.0
"#;

/// A `[select]` table, for the `--select` form of [`FULL_FIT_CONFIG`].
const SELECT_TABLE: &str = r#"
[select]
candidates = { Cm = ["a5"], Cmqs = ["a4", "m1"] }
criterion = "pse"
hierarchical = false
"#;

/// A campaign file with every field (the file fields of `campaign::file`).
const FULL_CAMPAIGN: &str = r#"
name = "every field"
description = "all the tables a campaign file may have"
shots = ["shots/*.toml", "shots/C-01.toml", "shots/C-0?.toml"]
config = "fit.toml"
whiteness = true

[override."C-05"]
config = "fit-mach.toml"

[[group]]
name = "pair"
shots = ["C-01", "C-02"]
config = "fit-mach.toml"

[[group]]
name = "trio"
shots = ["C-03", "C-04", "C-05"]

[[group_rule]]
mach_bin_width = 0.5
mach_bin_origin = 0.25
min_shots = 3
config = "fit.toml"

[database]
mach_step = 0.5
alpha_t_step_deg = 1.0

[select]
candidates = { Cm = ["a5"], CA = ["a4"] }
criterion = "bic"
hierarchical = true
"#;

/// A plan file with the optional tables the bundled plans leave out: `[sigma]`, `[fixed]`, a spun
/// shot and a full initial state.
const FULL_PLAN: &str = r#"
facility = "arf-207m"
mach_ref = 2.5
t_max_s = 2.0
[model]
mass_kg = 0.62
diameter_m = 0.05
ixx_kg_m2 = 1.6e-4
iyy_kg_m2 = 1.1e-4
izz_kg_m2 = 1.1e-4
xcg_m = 0.0135
[atmosphere]
pressure_pa = 101325.0
temperature_k = 293.15
relative_humidity = 0.4
[sigma]
position_m = 0.0005
angle_deg = 0.15
[aero]
CA = [[1.55, 0, 0], [-1.2, 2, 0]]
CN = [[0.25, 1, 0]]
Cm = [[-0.12, 1, 0]]
Cmqs = [[0.15, 0, 0], [-8.0, 2, 0]]
Clp = [[-0.02, 0, 0]]
[terms]
CA = ["a0", "a2"]
CN = ["a1"]
Cm = ["a1"]
Cmqs = ["a0", "a2"]
[fixed]
"Clp.a0" = -0.02
[[shot]]
mach = 2.8
alpha0_deg = 4.0
p_rad_s = 120.0
count = 3
[[shot]]
[shot.initial]
t_s = 0.0
x_m = 0.0
y_m = 0.01
z_m = -0.02
vx_m_s = 961.0
vy_m_s = 0.3
vz_m_s = -1.0
roll_deg = 0.0
pitch_deg = 6.0
yaw_deg = 3.0
p_rad_s = 0.0
q_rad_s = 3.0
r_rad_s = -4.0
[sweep]
alpha0_deg = [2, 6, 10]
max_shots = 3
"#;

/// A comparison table with every column filled, in another column order than the bundled one.
const FULL_TABLE: &str = "\
source,cmqs_sigma,cmqs,amplitude_deg,mach
forced oscillation,0.01,-0.116,2,1.8
\"forced, with a comma\",0,-0.203,5,2.2
ballistic range,,-0.213,10,2.6
";

// ----------------------------------------------------------------------------------------------
// Seeds and the folder they are loaded from.

/// The crate root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The text of a file of the crate.
fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// A valid file to mutate, and the name it is written under.
#[derive(Debug)]
struct Seed {
    /// Where it comes from (for messages).
    origin: &'static str,
    /// File name in the fixture folder; every message about it must contain this.
    file: &'static str,
    /// Its bytes.
    text: Vec<u8>,
}

impl Seed {
    fn new(origin: &'static str, file: &'static str, text: impl Into<Vec<u8>>) -> Self {
        Seed {
            origin,
            file,
            text: text.into(),
        }
    }

    /// A file of the crate.
    fn of(rel: &'static str, file: &'static str) -> Self {
        Seed::new(rel, file, read(rel))
    }
}

/// The fit configurations of the crate, and [`FULL_FIT_CONFIG`] without and with `[select]`.
fn fit_seeds() -> &'static [Seed] {
    static SEEDS: OnceLock<Vec<Seed>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let mut seeds: Vec<Seed> = [
            "tests/data/ref-cap-01.fit.toml",
            "tests/data/ref-fin-01.fit.toml",
            "tests/data/ref-shl-01.fit.toml",
            "tests/data/basic-finner/fit.toml",
            "tests/data/basic-finner/fit-mach.toml",
            "ranges/campaign/fit.toml",
            "ranges/examples/EX-CAP-01.select.fit.toml",
        ]
        .into_iter()
        .map(|rel| Seed::of(rel, FIT_FILE))
        .collect();
        seeds.push(Seed::new("FULL_FIT_CONFIG", FIT_FILE, FULL_FIT_CONFIG));
        seeds.push(Seed::new(
            "FULL_FIT_CONFIG + SELECT_TABLE",
            FIT_FILE,
            format!("{FULL_FIT_CONFIG}{SELECT_TABLE}"),
        ));
        seeds
    })
}

/// The campaign files of the crate and [`FULL_CAMPAIGN`]; their shots and configurations are in
/// the [`Fixture`].
fn campaign_seeds() -> &'static [Seed] {
    static SEEDS: OnceLock<Vec<Seed>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        vec![
            Seed::of("ranges/campaign/capsule.campaign.toml", CAMPAIGN_FILE),
            Seed::of(
                "tests/data/basic-finner/basic-finner.campaign.toml",
                CAMPAIGN_FILE,
            ),
            Seed::of(
                "tests/data/basic-finner/mach-terms.campaign.toml",
                CAMPAIGN_FILE,
            ),
            Seed::new("FULL_CAMPAIGN", CAMPAIGN_FILE, FULL_CAMPAIGN),
        ]
    })
}

/// The plan files of the crate and [`FULL_PLAN`]; the reference facility one of them names is in
/// the [`Fixture`].
fn plan_seeds() -> &'static [Seed] {
    static SEEDS: OnceLock<Vec<Seed>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        vec![
            Seed::of("ranges/examples/plan/capsule.plan.toml", PLAN_FILE),
            Seed::of("tests/data/ref-cap-01.plan.toml", PLAN_FILE),
            Seed::new("FULL_PLAN", PLAN_FILE, FULL_PLAN),
        ]
    })
}

/// `value[key]` cut to its first [`KEEP`] entries, when it is an array.
fn keep_first(value: &mut serde_json::Value, key: &str) {
    if let Some(a) = value.get_mut(key).and_then(|v| v.as_array_mut()) {
        a.truncate(KEEP);
    }
}

/// A fit result of the bundled campaign's report with its stations and history cut short.
fn trimmed_fit(mut v: serde_json::Value) -> serde_json::Value {
    keep_first(&mut v, "stations");
    keep_first(&mut v, "history");
    v
}

/// The result files `rangefit stability` takes: a fit result and a group fit result of the
/// bundled campaign's report, cut short (every field kept).
fn result_seeds() -> &'static [Seed] {
    static SEEDS: OnceLock<Vec<Seed>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let json = |rel: &str| -> serde_json::Value {
            serde_json::from_str(&read(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
        };
        let fit = trimmed_fit(json("report/C-01.fit.json"));
        let mut group = json("report/M3-pair.group.json");
        if let Some(members) = group.get_mut("members").and_then(|m| m.as_array_mut()) {
            members.truncate(KEEP);
            for m in members.iter_mut() {
                *m = trimmed_fit(m.take());
            }
        }
        let pretty = |v: &serde_json::Value| serde_json::to_string_pretty(v).expect("JSON");
        vec![
            Seed::new("report/C-01.fit.json", FIT_RESULT_FILE, pretty(&fit)),
            Seed::new(
                "report/M3-pair.group.json",
                GROUP_RESULT_FILE,
                pretty(&group),
            ),
        ]
    })
}

/// The bundled forced-oscillation table and [`FULL_TABLE`].
fn table_seeds() -> &'static [Seed] {
    static SEEDS: OnceLock<Vec<Seed>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        vec![
            Seed::of(
                "ranges/forced-oscillation/deployable-capsule-45deg-cfd.csv",
                TABLE_FILE,
            ),
            Seed::new("FULL_TABLE", TABLE_FILE, FULL_TABLE),
        ]
    })
}

/// The rows of [`FULL_TABLE`], compared with every mutated result that loads.
fn compare_rows() -> &'static [CompareRow] {
    static ROWS: OnceLock<Vec<CompareRow>> = OnceLock::new();
    ROWS.get_or_init(|| {
        parse_table(FULL_TABLE, std::path::Path::new("FULL_TABLE")).expect("FULL_TABLE")
    })
}

/// The folder of one test thread: what the seeds refer to (the bundled campaign's shot files for
/// the `shots` patterns, the fit configurations the campaigns name, the reference facility of
/// `ref-cap-01.plan.toml`), and the mutated file, written anew for each case. The repository is
/// only read; the folder goes when the thread ends.
struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    fn new() -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        let copy = |from: PathBuf, to: &str| {
            let to = dir.path().join(to);
            std::fs::create_dir_all(to.parent().expect("a folder")).expect("mkdir");
            std::fs::copy(&from, &to).unwrap_or_else(|e| panic!("{}: {e}", from.display()));
        };
        let shots = root().join("ranges/campaign/shots");
        for entry in std::fs::read_dir(&shots).expect("ranges/campaign/shots") {
            let name = entry.expect("entry").file_name();
            let name = name.to_string_lossy();
            if name.ends_with(".toml") {
                copy(shots.join(&*name), &format!("shots/{name}"));
            }
        }
        copy(root().join("ranges/campaign/fit.toml"), "fit.toml");
        copy(
            root().join("tests/data/basic-finner/fit-mach.toml"),
            "fit-mach.toml",
        );
        copy(
            root().join("tests/data/reference/ref-arf-207m.toml"),
            "reference/ref-arf-207m.toml",
        );
        Fixture { dir }
    }
}

thread_local! {
    static FIXTURE: Fixture = Fixture::new();
}

/// Write `bytes` as `file` in this thread's fixture folder; its path. The old file is removed
/// first: ext4 forces a file truncated and written again to disk when it is closed
/// (`auto_da_alloc`), which made the cases wait on the disk.
fn write(file: &str, bytes: &[u8]) -> PathBuf {
    FIXTURE.with(|f| {
        let path = f.dir.path().join(file);
        let _ = std::fs::remove_file(&path);
        std::fs::write(&path, bytes).expect("write");
        path
    })
}

// ----------------------------------------------------------------------------------------------
// Mutations.

/// How a file is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Toml,
    Json,
    Csv,
}

/// What a cell operation does to one cell of a table row.
#[derive(Debug, Clone, Copy)]
enum CellOp {
    /// Remove it (the row gets one field fewer).
    Delete,
    /// Write it twice (one field more).
    Duplicate,
    /// Swap it with the next cell of its row.
    SwapNext,
    /// Replace it by a [`CSV_TOKENS`] entry (index modulo their number).
    Replace(usize),
}

/// One edit of a file. Positions are taken modulo what the file has, so every edit applies to
/// every file (one with no such position is left as it is).
#[derive(Debug, Clone)]
enum Mutation {
    /// Replace, insert or delete bytes: `(position, kind, byte)` as `input_errors.rs`'s `mutate`.
    Bytes(Vec<(usize, u8, u8)>),
    /// Cut the file after `len` bytes (modulo its length + 1).
    Truncate(usize),
    /// Delete line `at`, or write it twice.
    Line { at: usize, duplicate: bool },
    /// Replace the value of the `at`-th `key = value` line (TOML; a `[table]` header becomes
    /// `table = value`) or `"key": value` line (JSON) by replacement `value` of the format.
    RetypeLine { at: usize, value: usize },
    /// Replace the `at`-th value of the parsed tree (pre-order, root excluded) by replacement
    /// `value` of the format, and write the tree back: a type change that keeps the syntax.
    RetypeNode { at: usize, value: usize },
    /// A cell of row `line` (CSV).
    Cell {
        line: usize,
        cell: usize,
        op: CellOp,
    },
    /// Drop column `cell` from every row, or swap it with the next one (CSV).
    Column { cell: usize, swap: bool },
}

/// Values of every TOML type (and some that TOML rejects) to put in place of a value.
const TOML_VALUES: [&str; 27] = [
    "\"text\"",
    "\"\"",
    "0",
    "-1",
    "2.5",
    "-0.0",
    "1e400",
    "nan",
    "inf",
    "-inf",
    "true",
    "false",
    "[]",
    "[1, 2]",
    "[\"a0\", \"a9\"]",
    "[[1.0, 0, 0]]",
    "[[1.0, 0.5, 10]]",
    "{}",
    "{ a = 1 }",
    "1979-05-27T07:32:00Z",
    "18446744073709551615",
    "9223372036854775807",
    "\"../no-such.toml\"",
    "\"shots/*.toml\"",
    "\"[\"",
    "\"arf-207m\"",
    "\"C-01\"",
];

/// Values of every JSON type (and some that a result's fields reject) to put in place of a value.
const JSON_VALUES: [&str; 20] = [
    "0",
    "-1",
    "2.5",
    "1e308",
    "-1e308",
    "1e400",
    "18446744073709551616",
    "-0",
    "\"text\"",
    "\"\"",
    "null",
    "true",
    "false",
    "[]",
    "[1]",
    "[null]",
    "{}",
    "{\"a\": 1}",
    "\"Cm\"",
    "\"a1\"",
];

/// Cell values a table may hold by mistake.
const CSV_TOKENS: [&str; 16] = [
    "", "x", "nan", "NaN", "inf", "-1", "0", "90", "1e999", "\"", "\"a,b\"", " 1 ", "1,2", "mach",
    "-0", "\u{feff}",
];

/// Bytes that make TOML, JSON and CSV interesting, and bytes that are not UTF-8.
fn interesting_byte() -> impl Strategy<Value = u8> {
    prop_oneof![
        Just(b'"'),
        Just(b'\''),
        Just(b'['),
        Just(b']'),
        Just(b'{'),
        Just(b'}'),
        Just(b'='),
        Just(b':'),
        Just(b','),
        Just(b'\n'),
        Just(b'#'),
        Just(b'.'),
        Just(b'-'),
        Just(b'0'),
        Just(b'9'),
        Just(b'e'),
        Just(0xff),
        Just(0xc3),
        Just(0x80),
        any::<u8>(),
    ]
}

/// One mutation of a file of `format`.
fn mutation(format: Format) -> BoxedStrategy<Mutation> {
    let bytes = proptest::collection::vec(
        (any::<usize>(), any::<u8>(), interesting_byte()),
        1..=MAX_BYTE_EDITS,
    )
    .prop_map(Mutation::Bytes);
    let truncate = any::<usize>().prop_map(Mutation::Truncate);
    let line = (any::<usize>(), any::<bool>())
        .prop_map(|(at, duplicate)| Mutation::Line { at, duplicate });
    match format {
        Format::Toml | Format::Json => {
            let retype_line = (any::<usize>(), any::<usize>())
                .prop_map(|(at, value)| Mutation::RetypeLine { at, value });
            let retype_node = (any::<usize>(), any::<usize>())
                .prop_map(|(at, value)| Mutation::RetypeNode { at, value });
            prop_oneof![bytes, truncate, line, retype_line, retype_node].boxed()
        }
        Format::Csv => {
            let op = prop_oneof![
                Just(CellOp::Delete),
                Just(CellOp::Duplicate),
                Just(CellOp::SwapNext),
                any::<usize>().prop_map(CellOp::Replace),
            ];
            let cell = (any::<usize>(), any::<usize>(), op)
                .prop_map(|(line, cell, op)| Mutation::Cell { line, cell, op });
            let column = (any::<usize>(), any::<bool>())
                .prop_map(|(cell, swap)| Mutation::Column { cell, swap });
            prop_oneof![bytes, truncate, line, cell, column].boxed()
        }
    }
}

/// One to [`MAX_MUTATIONS`] mutations of a file of `format`.
fn mutations(format: Format) -> impl Strategy<Value = Vec<Mutation>> {
    proptest::collection::vec(mutation(format), 1..=MAX_MUTATIONS)
}

/// The lines of `bytes` (split at `\n`, which each line but the last loses).
fn lines(bytes: &[u8]) -> Vec<Vec<u8>> {
    bytes.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect()
}

/// [`lines`] joined back.
fn unlines(lines: &[Vec<u8>]) -> Vec<u8> {
    lines.join(&b'\n')
}

/// `bytes` with the bytes edits of [`Mutation::Bytes`] applied.
fn edit_bytes(bytes: &[u8], edits: &[(usize, u8, u8)]) -> Vec<u8> {
    let mut v = bytes.to_vec();
    for &(pos, kind, byte) in edits {
        let i = if v.is_empty() { 0 } else { pos % v.len() };
        match kind % 3 {
            0 if !v.is_empty() => v[i] = byte,
            1 => v.insert(i, byte),
            _ if !v.is_empty() => {
                v.remove(i);
            }
            _ => {}
        }
    }
    v
}

/// The lines whose value [`Mutation::RetypeLine`] may replace, with where the value starts (`None`:
/// a TOML table header, which becomes `name = value`).
fn value_lines(lines: &[Vec<u8>], format: Format) -> Vec<(usize, Option<usize>)> {
    let mut out = vec![];
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_ascii();
        match format {
            Format::Toml => {
                if t.starts_with(b"#") {
                    continue;
                }
                if let Some(eq) = l.iter().position(|&b| b == b'=') {
                    out.push((i, Some(eq + 1)));
                } else if t.starts_with(b"[") {
                    out.push((i, None));
                }
            }
            Format::Json => {
                if let Some(colon) = l.windows(3).position(|w| w == b"\": ") {
                    out.push((i, Some(colon + 2)));
                } else if !t.is_empty() && !t.iter().all(|b| b"{}[],".contains(b)) {
                    // An array element on a line of its own.
                    out.push((i, Some(l.len() - l.trim_ascii_start().len())));
                }
            }
            Format::Csv => {}
        }
    }
    out
}

/// `bytes` with the value of one line replaced ([`Mutation::RetypeLine`]).
fn retype_line(bytes: &[u8], format: Format, at: usize, value: &str) -> Vec<u8> {
    let mut ls = lines(bytes);
    let candidates = value_lines(&ls, format);
    if candidates.is_empty() {
        return bytes.to_vec();
    }
    let (i, start) = candidates[at % candidates.len()];
    let line = &ls[i];
    let new = match start {
        Some(s) => {
            let mut n = line[..s].to_vec();
            n.push(b' ');
            n.extend_from_slice(value.as_bytes());
            if format == Format::Json && line.trim_ascii_end().ends_with(b",") {
                n.push(b',');
            }
            n
        }
        None => {
            let name: Vec<u8> = line
                .trim_ascii()
                .iter()
                .copied()
                .filter(|&b| b != b'[' && b != b']')
                .collect();
            [name.as_slice(), b" = ", value.as_bytes()].concat()
        }
    };
    ls[i] = new;
    unlines(&ls)
}

/// Replace the `n`-th value below `v` (pre-order, `v` itself excluded) by `new`; false when there
/// are fewer values (`n` is then lowered by their number).
fn replace_json(v: &mut serde_json::Value, n: &mut usize, new: &serde_json::Value) -> bool {
    let children: Vec<&mut serde_json::Value> = match v {
        serde_json::Value::Array(a) => a.iter_mut().collect(),
        serde_json::Value::Object(o) => o.values_mut().collect(),
        _ => return false,
    };
    for c in children {
        if *n == 0 {
            *c = new.clone();
            return true;
        }
        *n -= 1;
        if replace_json(c, n, new) {
            return true;
        }
    }
    false
}

/// The number of values below `v` (root excluded).
fn count_json(v: &serde_json::Value) -> usize {
    match v {
        serde_json::Value::Array(a) => a.iter().map(|c| 1 + count_json(c)).sum(),
        serde_json::Value::Object(o) => o.values().map(|c| 1 + count_json(c)).sum(),
        _ => 0,
    }
}

/// [`replace_json`] for TOML.
fn replace_toml(v: &mut toml::Value, n: &mut usize, new: &toml::Value) -> bool {
    let children: Vec<&mut toml::Value> = match v {
        toml::Value::Array(a) => a.iter_mut().collect(),
        toml::Value::Table(t) => t.iter_mut().map(|(_, v)| v).collect(),
        _ => return false,
    };
    for c in children {
        if *n == 0 {
            *c = new.clone();
            return true;
        }
        *n -= 1;
        if replace_toml(c, n, new) {
            return true;
        }
    }
    false
}

/// [`count_json`] for TOML.
fn count_toml(v: &toml::Value) -> usize {
    match v {
        toml::Value::Array(a) => a.iter().map(|c| 1 + count_toml(c)).sum(),
        toml::Value::Table(t) => t.values().map(|c| 1 + count_toml(c)).sum(),
        _ => 0,
    }
}

/// `bytes` with one value of its tree replaced ([`Mutation::RetypeNode`]); unchanged when it does
/// not parse (an earlier mutation broke it) or the replacement is not a value of the format.
fn retype_node(bytes: &[u8], format: Format, at: usize, value: usize) -> Vec<u8> {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return bytes.to_vec();
    };
    match format {
        Format::Toml => {
            let new = TOML_VALUES[value % TOML_VALUES.len()];
            let (Ok(mut tree), Ok(new)) = (
                text.parse::<toml::Table>().map(toml::Value::Table),
                format!("v = {new}").parse::<toml::Table>(),
            ) else {
                return bytes.to_vec();
            };
            let total = count_toml(&tree);
            if total == 0 {
                return bytes.to_vec();
            }
            replace_toml(&mut tree, &mut (at % total), &new["v"]);
            toml::to_string(&tree).map_or_else(|_| bytes.to_vec(), String::into_bytes)
        }
        Format::Json => {
            let new = JSON_VALUES[value % JSON_VALUES.len()];
            let (Ok(mut tree), Ok(new)) = (
                serde_json::from_str::<serde_json::Value>(text),
                serde_json::from_str::<serde_json::Value>(new),
            ) else {
                return bytes.to_vec();
            };
            let total = count_json(&tree);
            if total == 0 {
                return bytes.to_vec();
            }
            replace_json(&mut tree, &mut (at % total), &new);
            serde_json::to_vec_pretty(&tree).unwrap_or_else(|_| bytes.to_vec())
        }
        Format::Csv => bytes.to_vec(),
    }
}

/// The cells of a table row (split at every comma, quoted or not: a mutation need not respect
/// quoting).
fn cells(line: &[u8]) -> Vec<Vec<u8>> {
    line.split(|&b| b == b',').map(<[u8]>::to_vec).collect()
}

/// `bytes` with one cell of one row changed ([`Mutation::Cell`]).
fn edit_cell(bytes: &[u8], line: usize, cell: usize, op: CellOp) -> Vec<u8> {
    let mut ls = lines(bytes);
    let i = line % ls.len();
    let mut cs = cells(&ls[i]);
    let j = cell % cs.len();
    match op {
        CellOp::Delete => {
            cs.remove(j);
        }
        CellOp::Duplicate => cs.insert(j, cs[j].clone()),
        CellOp::SwapNext => {
            if j + 1 < cs.len() {
                cs.swap(j, j + 1);
            }
        }
        CellOp::Replace(k) => cs[j] = CSV_TOKENS[k % CSV_TOKENS.len()].as_bytes().to_vec(),
    }
    ls[i] = cs.join(&b',');
    unlines(&ls)
}

/// `bytes` with a column dropped or swapped with the next in every row ([`Mutation::Column`]).
fn edit_column(bytes: &[u8], cell: usize, swap: bool) -> Vec<u8> {
    let mut ls = lines(bytes);
    let width = ls.first().map_or(1, |l| cells(l).len());
    let j = cell % width;
    for l in ls.iter_mut().filter(|l| !l.is_empty()) {
        let mut cs = cells(l);
        if swap && j + 1 < cs.len() {
            cs.swap(j, j + 1);
        } else if !swap && j < cs.len() {
            cs.remove(j);
        }
        *l = cs.join(&b',');
    }
    unlines(&ls)
}

/// `seed` with `mutations` applied in turn.
fn apply(seed: &[u8], mutations: &[Mutation], format: Format) -> Vec<u8> {
    let mut v = seed.to_vec();
    for m in mutations {
        v = match m {
            Mutation::Bytes(edits) => edit_bytes(&v, edits),
            Mutation::Truncate(len) => v[..len % (v.len() + 1)].to_vec(),
            Mutation::Line { at, duplicate } => {
                let mut ls = lines(&v);
                let i = at % ls.len();
                if *duplicate {
                    ls.insert(i, ls[i].clone());
                } else {
                    ls.remove(i);
                }
                unlines(&ls)
            }
            Mutation::RetypeLine { at, value } => {
                let values: &[&str] = match format {
                    Format::Toml => &TOML_VALUES,
                    _ => &JSON_VALUES,
                };
                retype_line(&v, format, *at, values[value % values.len()])
            }
            Mutation::RetypeNode { at, value } => retype_node(&v, format, *at, *value),
            Mutation::Cell { line, cell, op } => edit_cell(&v, *line, *cell, *op),
            Mutation::Column { cell, swap } => edit_column(&v, *cell, *swap),
        };
    }
    v
}

// ----------------------------------------------------------------------------------------------
// The checks.

/// Names of the Rust types behind a file's fields, which a message must not show as words: it
/// speaks of numbers, whole numbers, arrays and tables (`input::error::plain_words`).
const RUST_WORDS: [&str; 10] = [
    "f64", "f32", "usize", "u8", "u16", "u32", "u64", "i32", "i64", "Option",
];

/// serde's words for the containers, which a message must not show either.
const SERDE_PHRASES: [&str; 9] = [
    "invalid type: sequence",
    "invalid type: map",
    "invalid value: map",
    "expected map",
    "expected a map",
    "expected a sequence",
    "string or map",
    "expected struct",
    "unit variant",
];

/// The [`RUST_WORDS`] (as whole words) and [`SERDE_PHRASES`] in `msg`.
fn rust_words(msg: &str) -> Vec<&'static str> {
    let words: Vec<&str> = msg
        .split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .collect();
    let mut found: Vec<&str> = RUST_WORDS
        .into_iter()
        .filter(|w| words.contains(w))
        .collect();
    found.extend(SERDE_PHRASES.into_iter().filter(|p| msg.contains(p)));
    found
}

/// The load returned (a panic fails the case); when it failed, its message names `file` and is in
/// the file's words.
fn names_file<T, E: Display>(result: Result<T, E>, file: &str) -> Result<(), TestCaseError> {
    if let Err(e) = result {
        let msg = e.to_string();
        prop_assert!(
            msg.contains(file),
            "the message does not name {}: {}",
            file,
            msg
        );
        let found = rust_words(&msg);
        prop_assert!(found.is_empty(), "the message says {:?}: {}", found, msg);
    }
    Ok(())
}

/// Every property's configuration: [`CASES`] cases from [`SEED`].
fn config() -> ProptestConfig {
    ProptestConfig {
        cases: CASES,
        rng_seed: RngSeed::Fixed(SEED),
        ..ProptestConfig::default()
    }
}

/// Every seed loads as it is, so the mutations start from valid files (and the fixture holds what
/// they refer to).
#[test]
fn seeds_load() {
    for s in fit_seeds() {
        let path = write(s.file, &s.text);
        // `--config` alone takes no `[select]` table.
        if !s.text.windows(8).any(|w| w == b"[select]") {
            loads(s, FitConfig::load(&path));
        }
        loads(s, load_config(&path));
    }
    for s in campaign_seeds() {
        loads(s, Campaign::load(&write(s.file, &s.text)));
    }
    for s in plan_seeds() {
        loads(s, load_plan(&write(s.file, &s.text)));
    }
    for s in result_seeds() {
        loads(
            s,
            load_source(&write(s.file, &s.text), Uncertainty::Total, true),
        );
    }
    for s in table_seeds() {
        loads(s, load_table(&write(s.file, &s.text)));
    }
}

/// Panic with the seed's origin and the message when `result` is an error.
#[track_caller]
fn loads<T, E: Display>(seed: &Seed, result: Result<T, E>) {
    if let Err(e) = result {
        panic!("seed {}: {e}", seed.origin);
    }
}

/// Whether two files are the same: the same tree when both parse (a tree written back loses its
/// comments and layout, which is no change), else the same bytes.
fn same(a: &[u8], b: &[u8], format: Format) -> bool {
    let text = |x: &[u8]| std::str::from_utf8(x).map(str::to_owned).ok();
    match (format, text(a), text(b)) {
        (Format::Toml, Some(x), Some(y)) => {
            match (x.parse::<toml::Table>(), y.parse::<toml::Table>()) {
                (Ok(p), Ok(q)) => p == q,
                _ => a == b,
            }
        }
        (Format::Json, Some(x), Some(y)) => {
            match (
                serde_json::from_str::<serde_json::Value>(&x),
                serde_json::from_str::<serde_json::Value>(&y),
            ) {
                (Ok(p), Ok(q)) => p == q,
                _ => a == b,
            }
        }
        _ => a == b,
    }
}

/// Every kind of mutation changes every seed for some of its parameters: none is a silent no-op
/// (a retype whose tree cannot be written back, a line pattern no seed has), so the cases test
/// what they say.
#[test]
fn every_mutation_changes_every_seed() {
    /// A mutation's name, how to make it from a parameter, the formats it applies to.
    type Kind = (&'static str, fn(usize) -> Mutation, &'static [Format]);
    let kinds: [Kind; 7] = [
        (
            "Bytes",
            |k| Mutation::Bytes(vec![(k, 0, b'"')]),
            &[Format::Toml, Format::Json, Format::Csv],
        ),
        (
            "Truncate",
            |k| Mutation::Truncate(k),
            &[Format::Toml, Format::Json, Format::Csv],
        ),
        (
            "Line",
            |k| Mutation::Line {
                at: k,
                duplicate: k % 2 == 0,
            },
            &[Format::Toml, Format::Json, Format::Csv],
        ),
        (
            "RetypeLine",
            |k| Mutation::RetypeLine { at: k, value: k },
            &[Format::Toml, Format::Json],
        ),
        (
            "RetypeNode",
            |k| Mutation::RetypeNode { at: k, value: k },
            &[Format::Toml, Format::Json],
        ),
        (
            "Cell",
            |k| Mutation::Cell {
                line: k,
                cell: k,
                op: CellOp::Replace(1),
            },
            &[Format::Csv],
        ),
        (
            "Column",
            |k| Mutation::Column {
                cell: k,
                swap: k % 2 == 0,
            },
            &[Format::Csv],
        ),
    ];
    let kinds_of_files: [(Format, &[Seed]); 5] = [
        (Format::Toml, fit_seeds()),
        (Format::Toml, campaign_seeds()),
        (Format::Toml, plan_seeds()),
        (Format::Json, result_seeds()),
        (Format::Csv, table_seeds()),
    ];
    for (format, seeds) in kinds_of_files {
        for s in seeds {
            for (name, make, formats) in &kinds {
                if !formats.contains(&format) {
                    continue;
                }
                // A retype must change the tree; the others change bytes (in a comment, maybe).
                let retype = name.starts_with("Retype");
                let changed = (0..10).filter(|&k| {
                    let v = apply(&s.text, &[make(k)], format);
                    if retype {
                        !same(&v, &s.text, format)
                    } else {
                        v != s.text
                    }
                });
                assert!(changed.count() >= 5, "{name} leaves {} as it is", s.origin);
            }
        }
    }
}

// ----------------------------------------------------------------------------------------------
// What the properties found, as examples.

/// `text` with `from` (which it must contain) replaced by `to`, once.
#[track_caller]
fn edited(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "no {from:?} in the seed");
    text.replacen(from, to, 1)
}

/// The message of the error `result` must be.
#[track_caller]
fn message<T, E: Display>(result: Result<T, E>) -> String {
    match result {
        Ok(_) => panic!("it loaded, expected an error"),
        Err(e) => e.to_string(),
    }
}

/// A fit configuration a campaign names that is not there (a typo, an empty name, a folder) is
/// an error of the campaign file's field; it was the missing file's own "cannot read", which does
/// not say which file named it.
#[test]
fn campaign_config_that_is_not_there() {
    for (from, to, field) in [
        (
            "config = \"fit.toml\"\nwhiteness",
            "config = \"\"\nwhiteness",
            "field 'config'",
        ),
        (
            "[override.\"C-05\"]\nconfig = \"fit-mach.toml\"",
            "[override.\"C-05\"]\nconfig = \"fit-mach.tom\"",
            "field 'override.\"C-05\".config'",
        ),
        (
            "shots = [\"C-01\", \"C-02\"]\nconfig = \"fit-mach.toml\"",
            "shots = [\"C-01\", \"C-02\"]\nconfig = \"../fit-mach.toml\"",
            "field 'group[0].config'",
        ),
        (
            "min_shots = 3\nconfig = \"fit.toml\"",
            "min_shots = 3\nconfig = \"shots\"",
            "field 'group_rule[0].config'",
        ),
    ] {
        let path = write(CAMPAIGN_FILE, edited(FULL_CAMPAIGN, from, to).as_bytes());
        assert_has(
            &message(Campaign::load(&path)),
            &[
                CAMPAIGN_FILE,
                field,
                "expected an existing fit configuration, found no file at",
                "relative to the campaign file",
            ],
        );
    }
}

/// A plan's facility that is not found names the plan file and its field: a name was reported
/// against the plan's folder, a path with no file by the missing file's "cannot read".
#[test]
fn plan_facility_that_is_not_there() {
    let path = write(
        PLAN_FILE,
        edited(FULL_PLAN, "\"arf-207m\"", "\"arf-2070m\"").as_bytes(),
    );
    assert_has(
        &message(load_plan(&path)),
        &[
            &format!("{PLAN_FILE}: field 'facility': no facility file 'arf-2070m.toml' found"),
            "bundled with rangefit",
        ],
    );
    let path = write(
        PLAN_FILE,
        edited(FULL_PLAN, "\"arf-207m\"", "\"reference/no-such.toml\"").as_bytes(),
    );
    assert_has(
        &message(load_plan(&path)),
        &[
            &format!("{PLAN_FILE}: field 'facility': expected an existing facility file"),
            "no-such.toml",
            "relative to the plan file",
        ],
    );
}

/// A plan's term or held value that is wrong names its own field, not `terms` for all of them.
#[test]
fn plan_term_errors_name_their_field() {
    for (from, to, expect) in [
        (
            "\"Clp.a0\" = -0.02",
            "\"Clp.a0\" = nan",
            "field 'fixed.\"Clp.a0\"': must be finite",
        ),
        (
            "mach_ref = 2.5",
            "mach_ref = -1.0",
            "field 'mach_ref': must be a finite number ≥ 0, found -1",
        ),
        (
            "CN = [\"a1\"]",
            "CN = [\"b1\"]",
            "field 'terms.CN': 'b1' is not an exponent key",
        ),
    ] {
        let path = write(PLAN_FILE, edited(FULL_PLAN, from, to).as_bytes());
        assert_has(&message(load_plan(&path)), &[PLAN_FILE, expect]);
    }
}

/// The JSON of a result seed, `edit`ed and written; its path.
fn edited_result(seed: usize, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let s = &result_seeds()[seed];
    let mut v: serde_json::Value = serde_json::from_slice(&s.text).expect("seed JSON");
    edit(&mut v);
    write(s.file, &serde_json::to_vec_pretty(&v).expect("JSON"))
}

/// A result whose Mach range is reversed made `rangefit stability` panic (`f64::clamp` in
/// `default_machs`, "min > max"); it is now an error naming the file and the field, as are a body
/// and an air the analysis cannot divide by.
#[test]
fn result_values_the_analysis_cannot_use() {
    let path = edited_result(0, |v| {
        let r = v["mach_range"].as_array_mut().expect("mach_range");
        r.reverse();
    });
    assert_has(
        &message(load_source(&path, Uncertainty::Total, true)),
        &[
            FIT_RESULT_FILE,
            "field 'mach_range': expected [lowest, highest] with 0 ≤ lowest ≤ highest",
        ],
    );
    let path = edited_result(0, |v| v["alpha_t_range_deg"][0] = (-1.0).into());
    assert_has(
        &message(load_source(&path, Uncertainty::Total, true)),
        &[FIT_RESULT_FILE, "field 'alpha_t_range_deg'", "found [-1, "],
    );
    let path = edited_result(1, |v| v["members"][0]["body"]["iyy_kg_m2"] = 0.into());
    assert_has(
        &message(load_source(&path, Uncertainty::Total, true)),
        &[
            GROUP_RESULT_FILE,
            "field 'members[0].body.iyy_kg_m2': expected a number > 0, found 0",
        ],
    );
    let path = edited_result(0, |v| v["atmosphere"]["pressure_pa"] = 0.into());
    assert_has(
        &message(load_source(&path, Uncertainty::Total, true)),
        &[FIT_RESULT_FILE, "field 'atmosphere'", "air density"],
    );
    // The analysis itself no longer panics on a reversed range.
    let machs = rangefit::analysis::stability::result::default_machs([2.0, 1.5], 5);
    assert_eq!(machs.len(), 5);
}

/// A coefficient name of the wrong type in a result is told in the file's words ("a text or a
/// table"), not serde's ("string or map").
#[test]
fn result_enum_of_the_wrong_type_in_plain_words() {
    let path = edited_result(0, |v| {
        v["coefficients"][0]["coefficient"] = serde_json::json!([])
    });
    let msg = message(load_source(&path, Uncertainty::Total, true));
    assert_has(
        &msg,
        &[
            FIT_RESULT_FILE,
            "invalid type: an array, expected a text or a table",
        ],
    );
    assert!(rust_words(&msg).is_empty(), "{msg}");
}

proptest! {
    #![proptest_config(config())]

    /// A mutated fit configuration, read as `--config` ([`FitConfig::load`]) and as `--config`
    /// with `--select` ([`load_config`]): a configuration error names the file, never a panic.
    #[test]
    fn mutated_fit_config_names_the_file(
        seed in 0..fit_seeds().len(),
        edits in mutations(Format::Toml),
    ) {
        let s = &fit_seeds()[seed];
        let path = write(s.file, &apply(&s.text, &edits, Format::Toml));
        names_file(FitConfig::load(&path), s.file)?;
        names_file(load_config(&path), s.file)?;
    }

    /// A mutated campaign file ([`Campaign::load`]: patterns expanded, configurations loaded): a
    /// wrong field or a missing file it names is an error of the campaign file.
    #[test]
    fn mutated_campaign_names_the_file(
        seed in 0..campaign_seeds().len(),
        edits in mutations(Format::Toml),
    ) {
        let s = &campaign_seeds()[seed];
        let path = write(s.file, &apply(&s.text, &edits, Format::Toml));
        names_file(Campaign::load(&path), s.file)?;
    }

    /// A mutated plan file ([`load_plan`]: the facility found and loaded, the terms resolved): a
    /// wrong field or a facility that is not there is an error of the plan file.
    #[test]
    fn mutated_plan_names_the_file(
        seed in 0..plan_seeds().len(),
        edits in mutations(Format::Toml),
    ) {
        let s = &plan_seeds()[seed];
        let path = write(s.file, &apply(&s.text, &edits, Format::Toml));
        names_file(load_plan(&path), s.file)?;
    }

    /// A mutated fit or group result given to `rangefit stability` ([`load_source`]): recognised or
    /// not, readable or not, the message names the file; one that loads goes through the analysis
    /// and the comparison with a table, whatever its numbers, as the command would take it.
    #[test]
    fn mutated_result_names_the_file(
        seed in 0..result_seeds().len(),
        edits in mutations(Format::Json),
    ) {
        let s = &result_seeds()[seed];
        let path = write(s.file, &apply(&s.text, &edits, Format::Json));
        let loaded = load_source(&path, Uncertainty::Total, true);
        if let Ok((src, _)) = &loaded {
            // What `rangefit stability` does with a result it read: the analysis and the
            // comparison return, whatever the numbers.
            let _ = analyse(src, &AnalysisSettings::default());
            let _ = compare(src, compare_rows());
        }
        names_file(loaded, s.file)?;
    }

    /// A mutated `--compare` table ([`load_table`]): a missing column, a ragged row or a bad cell
    /// names the file (and the line).
    #[test]
    fn mutated_compare_table_names_the_file(
        seed in 0..table_seeds().len(),
        edits in mutations(Format::Csv),
    ) {
        let s = &table_seeds()[seed];
        let path = write(s.file, &apply(&s.text, &edits, Format::Csv));
        names_file(load_table(&path), s.file)?;
    }
}
