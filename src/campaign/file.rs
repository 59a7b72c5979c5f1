//! The campaign file (`<name>.campaign.toml`): serde structs that mirror it, and their resolution
//! into a [`Campaign`] (paths found, globs expanded, fit configurations loaded).
//!
//! ```toml
//! name = "capsule series"
//! description = "free text"               # optional
//! shots = ["shots/*.toml", "extra/X-1.toml"] # files or glob patterns, relative to this file
//! config = "fit.toml"                     # default fit configuration (optional; default: the
//!                                         # linear model of `FitConfig::default()`)
//!
//! [override."C-05"]                       # per-shot settings, by shot id
//! config = "fit-c05.toml"
//!
//! [[group]]                               # a multiple fit: shared aero terms, own initial states
//! name = "M2.5"
//! shots = ["C-05", "C-06", "C-07"]        # shot ids
//! config = "fit-group.toml"               # optional; default: the campaign's `config`
//!
//! [[group_rule]]                          # groups by rule: shots whose mean Mach falls in the
//! mach_bin_width = 0.5                    # same bin [origin + k·w, origin + (k+1)·w)
//! mach_bin_origin = 0.0                   # optional, default 0
//! min_shots = 2                           # optional, default 2: smaller bins make no group
//!
//! uncertainty = "total"                   # optional: a group's σ downstream (database, figures,
//!                                         # stability): "total" (default, with the shot-to-shot
//!                                         # scatter) or "statistical" (the joint fit's alone)
//!
//! [database]                              # optional: the aerodynamic-database grid
//! mach_step = 0.25                        # default 0.25
//! alpha_t_step_deg = 2.0                  # default 2
//! ```
//!
//! Shot files are taken in path order (sorted, duplicates dropped), so the campaign's results do
//! not depend on the order of the patterns or of the directory listing. A pattern (an entry with
//! `*`, `?` or `[`) that matches nothing is an error of the campaign file; a plain file that does
//! not exist is reported as that shot's failure, and the other shots go on.

use crate::fit::config::ConfigError;
use crate::fit::result::group::Uncertainty;
use crate::fit::FitConfig;
use crate::input::error::read_text;
use crate::input::InputError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a campaign file could not be resolved. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// The campaign file (or a pattern in it) is unreadable or wrong.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A fit configuration named by the campaign is wrong.
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// `[[group]]`: an explicit multiple fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupFile {
    /// Group name (also the stem of `<name>.group.json`).
    pub name: String,
    /// Shot ids of the group (at least 2).
    pub shots: Vec<String>,
    /// Fit configuration of the group, relative to the campaign file (default: the campaign's).
    #[serde(default)]
    pub config: Option<String>,
}

/// `[[group_rule]]`: groups of shots whose mean Mach number falls in the same bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupRuleFile {
    /// Bin width in Mach number (> 0).
    pub mach_bin_width: f64,
    /// Lower edge of bin 0 (default 0): bins are `[origin + k·w, origin + (k+1)·w)`.
    #[serde(default)]
    pub mach_bin_origin: f64,
    /// Fewest shots of a bin that make a group (default 2, at least 2).
    #[serde(default = "default_min_shots")]
    pub min_shots: usize,
    /// Fit configuration of the rule's groups, relative to the campaign file (default: the
    /// campaign's).
    #[serde(default)]
    pub config: Option<String>,
}

fn default_min_shots() -> usize {
    2
}

/// `[override."<id>"]`: per-shot settings.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OverrideFile {
    /// Fit configuration of this shot, relative to the campaign file.
    #[serde(default)]
    pub config: Option<String>,
}

/// `[database]`: the grid of the aerodynamic database.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatabaseFile {
    /// Mach-number step of the grid (default 0.25). Grid points are multiples of the step.
    pub mach_step: f64,
    /// α_t step of the grid, deg (default 2). Grid points are multiples of the step from 0.
    pub alpha_t_step_deg: f64,
}

impl Default for DatabaseFile {
    fn default() -> Self {
        DatabaseFile {
            mach_step: 0.25,
            alpha_t_step_deg: 2.0,
        }
    }
}

/// The campaign file, field for field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignFile {
    /// Campaign name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Shot files or glob patterns, relative to the campaign file.
    pub shots: Vec<String>,
    /// Default fit configuration, relative to the campaign file.
    #[serde(default)]
    pub config: Option<String>,
    /// Per-shot overrides by shot id.
    #[serde(default, rename = "override")]
    pub overrides: BTreeMap<String, OverrideFile>,
    /// Explicit groups.
    #[serde(default)]
    pub group: Vec<GroupFile>,
    /// Group rules.
    #[serde(default)]
    pub group_rule: Vec<GroupRuleFile>,
    /// Database grid.
    #[serde(default)]
    pub database: DatabaseFile,
    /// Model selection for the group fits (as a fit configuration's `[select]`).
    #[serde(default)]
    pub select: Option<crate::fit::studies::select::SelectFile>,
    /// Run the whiteness test (and the colour-corrected σ's) on every single fit, as
    /// `rangefit fit` does; off by default: it costs about a quarter of a capsule fit per shot.
    #[serde(default)]
    pub whiteness: bool,
    /// Which covariance of a group's shared terms the database, the coefficient figures and the
    /// stability sections take: `"total"` (default: the random-effects values and σ's, with the
    /// shot-to-shot scatter) or `"statistical"` (the joint fit's).
    #[serde(default)]
    pub uncertainty: Uncertainty,
}

/// A fit configuration with the file it came from (`None`: the built-in default).
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigSource {
    /// The configuration.
    pub config: FitConfig,
    /// Its file, when it has one.
    pub path: Option<PathBuf>,
}

/// An explicit group, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupSpec {
    /// Name.
    pub name: String,
    /// Shot ids.
    pub shots: Vec<String>,
    /// Its fit configuration.
    pub config: ConfigSource,
}

/// A group rule, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupRule {
    /// Bin width in Mach number.
    pub mach_bin_width: f64,
    /// Lower edge of bin 0.
    pub mach_bin_origin: f64,
    /// Fewest shots of a bin that make a group.
    pub min_shots: usize,
    /// Fit configuration of the rule's groups.
    pub config: ConfigSource,
}

impl GroupRule {
    /// Index of the bin holding Mach `m`.
    pub fn bin(&self, m: f64) -> i64 {
        ((m - self.mach_bin_origin) / self.mach_bin_width).floor() as i64
    }

    /// `[lo, hi)` of bin `k`.
    pub fn bin_edges(&self, k: i64) -> [f64; 2] {
        let lo = self.mach_bin_origin + k as f64 * self.mach_bin_width;
        [lo, lo + self.mach_bin_width]
    }

    /// The name of bin `k`, e.g. `M2.0–2.5` (decimals enough to tell the edges apart).
    pub fn bin_name(&self, k: i64) -> String {
        let [lo, hi] = self.bin_edges(k);
        let dec = decimals_for(self.mach_bin_width).max(decimals_for(self.mach_bin_origin));
        format!("M{lo:.dec$}\u{2013}{hi:.dec$}")
    }
}

/// Fewest decimals (1 to 4) that show `v` exactly enough.
/// `'A'` or `'A', 'B'`: ids as a message lists them.
fn quoted_list(ids: &[&str]) -> String {
    let q: Vec<String> = ids.iter().map(|id| format!("'{id}'")).collect();
    match q.len() {
        1 => format!("shot {}", q[0]),
        _ => format!("shots {}", q.join(", ")),
    }
}

fn decimals_for(v: f64) -> usize {
    (1..=4)
        .find(|&d| {
            let s = 10f64.powi(d as i32);
            ((v * s).round() - v * s).abs() < 1e-6
        })
        .unwrap_or(4)
}

/// A resolved campaign: the shot files to fit, the configurations, the groups to form.
#[derive(Debug, Clone, PartialEq)]
pub struct Campaign {
    /// Name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The campaign file.
    pub path: PathBuf,
    /// The shot files, sorted by path, without duplicates.
    pub shots: Vec<PathBuf>,
    /// The default fit configuration.
    pub config: ConfigSource,
    /// Per-shot configurations by shot id.
    pub overrides: BTreeMap<String, ConfigSource>,
    /// Explicit groups, in file order.
    pub groups: Vec<GroupSpec>,
    /// Group rules, in file order.
    pub rules: Vec<GroupRule>,
    /// Database grid.
    pub database: DatabaseFile,
    /// Model selection applied to the group fits (`[select]`), if any.
    pub select: Option<crate::fit::studies::select::SelectSettings>,
    /// Whether every single fit gets the whiteness test (`fit::studies::whiteness`).
    pub whiteness: bool,
    /// Which covariance of a group's shared terms downstream products take.
    pub uncertainty: Uncertainty,
}

impl Campaign {
    /// Read and resolve a campaign file.
    pub fn load(path: &Path) -> Result<Campaign, CampaignError> {
        let text = read_text(path)?;
        let file: CampaignFile =
            toml::from_str(&text).map_err(|e| InputError::toml(path, &text, &e))?;
        Campaign::from_file(file, path)
    }

    /// Resolve a parsed campaign file read from `path` (relative paths are relative to its folder).
    pub fn from_file(file: CampaignFile, path: &Path) -> Result<Campaign, CampaignError> {
        let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
        let field = |f: String, m: String| CampaignError::from(InputError::field(path, f, m));
        if file.name.trim().is_empty() {
            return Err(field("name".into(), "must not be empty".into()));
        }
        if file.shots.is_empty() {
            return Err(field(
                "shots".into(),
                "expected at least one shot file or pattern".into(),
            ));
        }
        let shots = shot_paths(&file.shots, &dir, path)?;

        // The configuration named by field `name` (`fallback` when none is); one that is not
        // there is an error of the campaign file, which names it.
        let load = |name: String,
                    rel: &Option<String>,
                    fallback: &ConfigSource|
         -> Result<ConfigSource, CampaignError> {
            match rel {
                None => Ok(fallback.clone()),
                Some(r) => {
                    let p = dir.join(r);
                    if !p.is_file() {
                        return Err(field(
                            name,
                            format!(
                                "expected an existing fit configuration, found no file at '{}' (from \"{r}\", relative to the campaign file)",
                                p.display()
                            ),
                        ));
                    }
                    Ok(ConfigSource {
                        config: FitConfig::load(&p)?,
                        path: Some(p),
                    })
                }
            }
        };
        let builtin = ConfigSource {
            config: FitConfig::default(),
            path: None,
        };
        let config = load("config".into(), &file.config, &builtin)?;
        let mut overrides = BTreeMap::new();
        for (id, o) in &file.overrides {
            overrides.insert(
                id.clone(),
                load(format!("override.\"{id}\".config"), &o.config, &config)?,
            );
        }
        let mut groups: Vec<GroupSpec> = Vec::new();
        for (i, g) in file.group.iter().enumerate() {
            if g.name.trim().is_empty() {
                return Err(field(
                    format!("group[{i}].name"),
                    "must not be empty".into(),
                ));
            }
            if groups.iter().any(|h| h.name == g.name) {
                return Err(field(
                    format!("group[{i}].name"),
                    format!("'{}' names two groups", g.name),
                ));
            }
            let mut ids = g.shots.clone();
            ids.sort();
            ids.dedup();
            if ids.len() < 2 {
                return Err(field(
                    format!("group[{i}].shots"),
                    format!(
                        "a group needs at least 2 distinct shots, found {}",
                        ids.len()
                    ),
                ));
            }
            groups.push(GroupSpec {
                name: g.name.clone(),
                shots: g.shots.clone(),
                config: load(format!("group[{i}].config"), &g.config, &config)?,
            });
        }
        let mut rules = Vec::new();
        for (i, r) in file.group_rule.iter().enumerate() {
            check_rule(r, i, &field)?;
            rules.push(GroupRule {
                mach_bin_width: r.mach_bin_width,
                mach_bin_origin: r.mach_bin_origin,
                min_shots: r.min_shots,
                config: load(format!("group_rule[{i}].config"), &r.config, &config)?,
            });
        }
        let db = file.database;
        check_database(&db, &field)?;
        let select = match &file.select {
            None => None,
            Some(f) => Some(crate::fit::studies::select::settings_from_file(
                f, path, None,
            )?),
        };
        Ok(Campaign {
            select,
            name: file.name,
            description: file.description,
            path: path.to_path_buf(),
            shots,
            config,
            overrides,
            groups,
            rules,
            database: db,
            whiteness: file.whiteness,
            uncertainty: file.uncertainty,
        })
    }

    /// Whether every explicit group's members are shots of the campaign, given the ids of the
    /// shots that loaded and how many shot files did not. An id no shot has is an error of the
    /// campaign file (field `group[i].shots`) when every shot file loaded, so a typo stops the
    /// campaign before its first fit; when some did not load the id may be one of theirs, and it
    /// is a warning (the group is then skipped, saying why).
    pub fn check_group_members<T>(
        &self,
        loaded_ids: &BTreeMap<String, T>,
        unloaded: usize,
    ) -> Result<Vec<String>, CampaignError> {
        let mut warnings = Vec::new();
        for (i, g) in self.groups.iter().enumerate() {
            let unknown: Vec<&str> = g
                .shots
                .iter()
                .filter(|id| !loaded_ids.contains_key(id.as_str()))
                .map(String::as_str)
                .collect();
            if unknown.is_empty() {
                continue;
            }
            let known: Vec<&str> = loaded_ids.keys().map(String::as_str).collect();
            let message = format!(
                "group '{}' names {} that no shot of the campaign has (its shots: {})",
                g.name,
                quoted_list(&unknown),
                known.join(", ")
            );
            if unloaded == 0 {
                return Err(
                    InputError::field(&self.path, format!("group[{i}].shots"), message).into(),
                );
            }
            warnings.push(format!(
                "{}: field 'group[{i}].shots': {message}, or of the {unloaded} shot file(s) that did not load",
                self.path.display()
            ));
        }
        Ok(warnings)
    }

    /// The folder of the campaign file (shot paths are shown relative to it).
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new(""))
    }

    /// A shot path as shown in summaries: relative to the campaign folder when inside it.
    pub fn display_path(&self, shot: &Path) -> String {
        shot.strip_prefix(self.dir())
            .unwrap_or(shot)
            .to_string_lossy()
            .replace('\\', "/")
    }

    /// The fit configuration of shot `id`.
    pub fn config_for(&self, id: &str) -> &ConfigSource {
        self.overrides.get(id).unwrap_or(&self.config)
    }
}

/// The shot files of the campaign's `shots` entries (relative to `dir`, the campaign file's
/// folder; a pattern expanded, sorted, without repeats); a pattern that matches nothing is an
/// error of its entry.
fn shot_paths(entries: &[String], dir: &Path, path: &Path) -> Result<Vec<PathBuf>, CampaignError> {
    let field = |f: String, m: String| CampaignError::from(InputError::field(path, f, m));
    let mut shots = Vec::new();
    for (i, entry) in entries.iter().enumerate() {
        let joined = dir.join(entry);
        if entry.contains(['*', '?', '[']) {
            let pattern = joined.to_string_lossy().into_owned();
            let paths = glob::glob(&pattern).map_err(|e| {
                field(
                    format!("shots[{i}]"),
                    format!("'{entry}' is not a valid glob pattern: {e}"),
                )
            })?;
            let before = shots.len();
            for p in paths {
                match p {
                    Ok(p) if p.is_file() => shots.push(p),
                    Ok(_) => {}
                    Err(e) => {
                        return Err(field(
                            format!("shots[{i}]"),
                            format!("'{entry}': cannot list {}", e.path().display()),
                        ))
                    }
                }
            }
            if shots.len() == before {
                return Err(field(
                    format!("shots[{i}]"),
                    format!("pattern '{entry}' matches no file (looked for {pattern})"),
                ));
            }
        } else {
            shots.push(joined);
        }
    }
    shots.sort();
    shots.dedup();
    Ok(shots)
}

/// A group rule's numbers: a bin width > 0, a finite origin, at least 2 shots.
fn check_rule(
    r: &GroupRuleFile,
    i: usize,
    field: &dyn Fn(String, String) -> CampaignError,
) -> Result<(), CampaignError> {
    if !(r.mach_bin_width.is_finite() && r.mach_bin_width > 0.0) {
        return Err(field(
            format!("group_rule[{i}].mach_bin_width"),
            format!("expected a number > 0, found {}", r.mach_bin_width),
        ));
    }
    if !r.mach_bin_origin.is_finite() {
        return Err(field(
            format!("group_rule[{i}].mach_bin_origin"),
            format!("expected a finite number, found {}", r.mach_bin_origin),
        ));
    }
    if r.min_shots < 2 {
        return Err(field(
            format!("group_rule[{i}].min_shots"),
            format!("a group needs at least 2 shots, found {}", r.min_shots),
        ));
    }
    Ok(())
}

/// The database's grid steps, each > 0.
fn check_database(
    db: &DatabaseFile,
    field: &dyn Fn(String, String) -> CampaignError,
) -> Result<(), CampaignError> {
    for (name, v) in [
        ("mach_step", db.mach_step),
        ("alpha_t_step_deg", db.alpha_t_step_deg),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(field(
                format!("database.{name}"),
                format!("expected a number > 0, found {v}"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bin_names_and_edges() {
        let r = GroupRule {
            mach_bin_width: 0.5,
            mach_bin_origin: 0.0,
            min_shots: 2,
            config: ConfigSource {
                config: FitConfig::default(),
                path: None,
            },
        };
        assert_eq!(r.bin(2.49), 4);
        assert_eq!(r.bin(2.5), 5);
        assert_eq!(r.bin_name(4), "M2.0\u{2013}2.5");
        let r = GroupRule {
            mach_bin_width: 0.25,
            ..r
        };
        assert_eq!(r.bin_name(9), "M2.25\u{2013}2.50");
    }
}
