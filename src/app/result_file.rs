//! The result files `stability`, `flight` and `report` read (`<id>.fit.json`, `<group>.group.json`), and what
//! to say when a user passes another of rangefit's files instead: each file the tool reads or
//! writes is recognised by its content and named, with the file to pass in its place.

use crate::fit::{FitResult, GroupFitResult};
use anyhow::Context;
use std::path::Path;

/// A result a command can analyse.
#[derive(Debug)]
pub enum ResultFile {
    /// A single fit, `<id>.fit.json`.
    Fit(Box<FitResult>),
    /// A multiple fit, `<group>.group.json`.
    Group(Box<GroupFitResult>),
}

/// What a command accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accept {
    /// A single fit only (`report`).
    Fit,
    /// A single fit or a group (`stability`).
    FitOrGroup,
}

impl Accept {
    fn wanted(self) -> &'static str {
        match self {
            Accept::Fit => "a fit result (<id>.fit.json, written by `rangefit fit` or `rangefit campaign`)",
            Accept::FitOrGroup => "a fit result (<id>.fit.json) or a group fit result (<group>.group.json), written by `rangefit fit` or `rangefit campaign`",
        }
    }
}

/// Read a result file; a file of another kind gets a message saying what it is and what to pass.
pub fn load_result(path: &Path, accept: Accept) -> anyhow::Result<ResultFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read the result file", path.display()))?;
    let value: serde_json::Value = match serde_json::from_str(&text) {
        Ok(v) => v,
        Err(e) => anyhow::bail!(
            "{}: {}; expected {}",
            path.display(),
            not_json_kind(&text).unwrap_or_else(|| format!("not JSON ({e})")),
            accept.wanted()
        ),
    };
    let is_group = value.get("members").is_some() && value.get("shots").is_some();
    let is_fit = value.get("shot_file").is_some() && value.get("coefficients").is_some();
    if is_group && accept == Accept::FitOrGroup {
        let g = read_as(value, path, "a group fit result", "rerun the campaign")?;
        return Ok(ResultFile::Group(Box::new(g)));
    }
    if is_fit {
        let f = read_as(value, path, "a fit result", "refit the shot")?;
        return Ok(ResultFile::Fit(Box::new(f)));
    }
    anyhow::bail!(
        "{}: {}; expected {}",
        path.display(),
        json_kind(&value, path),
        accept.wanted()
    )
}

/// A recognised result read into its type; a file of an older or newer layout says what to redo.
fn read_as<T: serde::de::DeserializeOwned>(
    value: serde_json::Value,
    path: &Path,
    kind: &str,
    remedy: &str,
) -> anyhow::Result<T> {
    serde_json::from_value(value).map_err(|e| {
        anyhow::anyhow!(
            "{}: {kind} that this rangefit cannot read ({}); {remedy} with this version",
            path.display(),
            crate::input::error::plain_words(&e.to_string())
        )
    })
}

/// Read a single fit's result (`report`); a group result is named as the wrong kind.
pub fn load_fit(path: &Path) -> anyhow::Result<FitResult> {
    match load_result(path, Accept::Fit)? {
        ResultFile::Fit(f) => Ok(*f),
        ResultFile::Group(_) => anyhow::bail!(
            "{}: a group fit result, which this command does not take: pass one member's <id>.fit.json",
            path.display()
        ),
    }
}

/// What a non-JSON file of rangefit's is, when it is recognisable.
fn not_json_kind(text: &str) -> Option<String> {
    if let Ok(table) = text.parse::<toml::Table>() {
        let has = |k: &str| table.contains_key(k);
        let kind = if has("shots") && (has("group") || has("group_rule") || has("name")) {
            "a campaign file: run `rangefit campaign` on it, then pass one of the <id>.fit.json or <group>.group.json files it writes"
        } else if has("measurements") {
            "a shot file: fit it with `rangefit fit` first and pass the <id>.fit.json it writes"
        } else if has("shot") && has("facility") {
            "a plan file (for `rangefit plan`), not a result"
        } else if has("seed") || has("t_max_s") {
            "a simulation spec (for `rangefit simulate`), not a result"
        } else if has("terms") || has("settings") || has("fixed") || has("select") {
            "a fit configuration (for `rangefit fit --config`), not a result"
        } else if has("station") {
            "a facility file, not a result"
        } else {
            return None;
        };
        return Some(kind.to_string());
    }
    let header = text.lines().next().unwrap_or("");
    if !header.contains(',') {
        return None;
    }
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let has = |c: &str| columns.contains(&c);
    let kind = if has("res_pitch_deg") {
        "a residuals table (<id>.residuals.csv): pass the <id>.fit.json beside it"
    } else if has("shot") && has("outcome") {
        "the campaign's shot summary (summary.csv): pass one shot's <id>.fit.json from the same folder"
    } else if has("group") && has("outcome") {
        "the campaign's groups table (groups.csv): pass one group's <group>.group.json from the same folder"
    } else if has("source_kind") && has("alpha_t_deg") {
        "the campaign's aerodynamic database (database.csv), not a fit result"
    } else if has("amplitude_deg") && has("cmqs") {
        "an effective-damping table: give it with --compare, beside a fit result"
    } else if has("station") && has("t_s") {
        "a measurement table: fit its shot file with `rangefit fit` first"
    } else {
        "a CSV table, not a result"
    };
    Some(kind.to_string())
}

/// What a JSON file that is not an accepted result is.
fn json_kind(v: &serde_json::Value, path: &Path) -> String {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(items) = v.as_array() {
        if items.iter().all(|g| g.get("origin").is_some()) && !items.is_empty() {
            return format!(
                "the campaign's groups table (groups.json): pass one group's <group>.group.json{}",
                beside(dir, ".group.json")
            );
        }
        return "a JSON array, not a result".into();
    }
    if v.get("members").is_some() {
        return "a group fit result, which this command does not take: pass one member's <id>.fit.json".into();
    }
    if v.get("shots_total").is_some() {
        return format!(
            "the campaign's shot summary (summary.json): pass one shot's <id>.fit.json{}",
            beside(dir, ".fit.json")
        );
    }
    if v.get("limit_cycles").is_some() {
        return "a stability result (<id>.stability.json), not a fit: pass the fit result it was made from".into();
    }
    if v.get("case").is_some() && v.get("rows").is_some() {
        return "a simulation truth file (<id>.truth.json): fit its shot file with `rangefit fit` first".into();
    }
    if v.get("total_s").is_some() || v.get("jobs").is_some() {
        return "the campaign's timing file (timing.json), not a result".into();
    }
    if v.get("combined").is_some() && v.get("swept_terms").is_some() {
        return "a plan result, not a fit result".into();
    }
    "JSON that is not a rangefit result".into()
}

/// ` (here: A, B, …)`: the files of that kind in `dir`, at most four, or nothing.
fn beside(dir: Option<&Path>, suffix: &str) -> String {
    let dir = dir.unwrap_or(Path::new("."));
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(suffix))
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    match names.len() {
        0 => String::new(),
        n if n <= 4 => format!(" (here: {})", names.join(", ")),
        n => format!(" (here: {}, … {n} in all)", names[..3].join(", ")),
    }
}

/// The source's convergence as a command takes it (`name`: the file, or the fit in memory): a result that did not converge is refused
/// (its coefficients are not a result) unless `allow_unconverged`, when the note to record in the
/// output is returned. `verb` and `done` name the command's use of it ("analyse", "analysed").
pub fn check_converged(
    name: &str,
    status: crate::fit::FitStatus,
    message: &str,
    allow_unconverged: bool,
    [verb, done]: [&str; 2],
) -> anyhow::Result<Option<String>> {
    if status.is_success() {
        return Ok(None);
    }
    if !allow_unconverged {
        anyhow::bail!(
            "{name}: the fit did not converge ({status}: {message}): its coefficients are not a result; refit it, or pass --allow-unconverged to {verb} it anyway (the output's notes record it)"
        );
    }
    Ok(Some(format!(
        "{done} with --allow-unconverged: the source did not converge ({status}: {message})"
    )))
}
