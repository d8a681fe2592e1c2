//! How a setting reaches a learner, and where it came from (issue 22.3, 27.3).
//!
//! One route: the learner's own default ← the task's tuned default (the study crate's
//! `learner_defaults`) ← a settings file (`--settings FILE`) ← the flags. Each learner file owns
//! its flags as a `clap::Args` group of `Option` fields (no clap defaults: the default is the
//! task's spec the group is applied to) and its checks; [`crate::LearnerArgs`] is `--algo` and
//! those groups, and [`crate::LearnerArgs::resolve`] walks the route.
//!
//! What a study ran with is written to `summary.json` as `"settings"` ([`Settings`]): one entry
//! per option of the chosen learner, keyed by its flag without `--` (`"lambda"`,
//! `"exploration-scale"`, `"creps-epsilon"`, ...), each `{"value": V, "source": S}`, where `V` is
//! the value as the flag takes it, as JSON (a number, a string such as `"cell:0.5"`, a list for
//! a comma-separated flag, `null` for an option that is off), and `S` is [`Source`]. CrKR's
//! kernel widths are the one setting `"bandwidths"`: a list (fixed widths, `--bandwidths`),
//! `"optimum"` (the oracle, `--bandwidths-from optimum`) or `{"samples": {"pilot": N}}` (the
//! samples schedule of the core's `crkr::widths`, first choice after N episodes:
//! `--bandwidths-from samples --bandwidth-pilot N`; source `schedule` when it is the task's
//! default).
//!
//! A settings file ([`SettingsFile`]) is any JSON object with such a `"settings"` object (a
//! `summary.json`, or the `tuned.json` that `metaprim tune` writes), optionally the learner it is
//! for (`"algo"`, or in a `summary.json` `parameters.learner.algo`) and the seeds it was tuned on,
//! `"tune_seeds": {"first": A, "last": B}` (inclusive).

use crate::Algo;
use core::fmt;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// Where a setting's value came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// The learner's own default (its options struct's `Default`).
    Default,
    /// The task's tuned default for this learner (differs from the learner's own).
    Task,
    /// A settings file (`--settings FILE`).
    File,
    /// A flag on the command line.
    Flag,
    /// The samples schedule chooses it during the run (CrKR's kernel widths).
    Schedule,
}

/// One setting of `summary.json`: its value as the flag takes it, and where it came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Setting {
    /// The value, as the flag would take it, in JSON.
    pub value: Value,
    /// Where it came from.
    pub source: Source,
}

/// The settings of a study's learner, keyed by flag name without `--` (module docs).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Settings(pub BTreeMap<String, Setting>);

impl Settings {
    /// The settings as a JSON object (for `summary.json`).
    pub fn to_json(&self) -> Value {
        // Values and two-word enums only: this cannot fail.
        serde_json::to_value(self).unwrap_or_default()
    }

    /// The entry of `key`.
    pub fn get(&self, key: &str) -> Option<&Setting> {
        self.0.get(key)
    }

    /// Whether there are no settings (a spec built in code, not resolved from flags).
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Largest settings file read (`summary.json`s are a few KiB, a λ sweep's some tens).
pub const MAX_SETTINGS_BYTES: u64 = 4 << 20;

/// A settings file's content that matters (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct SettingsFile {
    /// The file, for messages.
    pub path: String,
    /// The learner the file is for, if it says.
    pub algo: Option<String>,
    /// Each setting's value, keyed by flag name without `--`.
    pub values: BTreeMap<String, Value>,
    /// The seeds it was tuned on, `(first, last)` inclusive, if it records them.
    pub tune_seeds: Option<(u64, u64)>,
}

impl SettingsFile {
    /// Reads the parsed JSON `v` of file `path` (module docs for the shape).
    pub fn from_json(path: &str, v: &Value) -> Result<Self, OptionError> {
        let bad = |why: String| OptionError::SettingsFile {
            path: path.to_string(),
            why,
        };
        let o = v
            .as_object()
            .ok_or_else(|| bad("not a JSON object".into()))?;
        let s = o
            .get("settings")
            .and_then(Value::as_object)
            .ok_or_else(|| bad("no \"settings\" object".into()))?;
        let mut values = BTreeMap::new();
        for (k, e) in s {
            let e = e.as_object().ok_or_else(|| {
                bad(format!(
                    "settings entry {k:?} is not an object {{\"value\": ..., \"source\": ...}}"
                ))
            })?;
            if let Some(extra) = e.keys().find(|x| *x != "value" && *x != "source") {
                return Err(bad(format!(
                    "settings entry {k:?} has {extra:?}: an entry holds \"value\" and \"source\" only"
                )));
            }
            if let Some(src) = e.get("source") {
                serde_json::from_value::<Source>(src.clone()).map_err(|_| {
                    bad(format!(
                        "settings entry {k:?}: source {src} is not default, task, file, flag or schedule"
                    ))
                })?;
            }
            let value = e
                .get("value")
                .ok_or_else(|| bad(format!("settings entry {k:?} has no \"value\"")))?;
            values.insert(k.clone(), value.clone());
        }
        let algo = o
            .get("parameters")
            .and_then(|p| p.get("learner"))
            .and_then(|l| l.get("algo"))
            .or_else(|| o.get("algo"))
            .map(|a| {
                a.as_str()
                    .map(str::to_string)
                    .ok_or_else(|| bad(format!("\"algo\" {a} is not a string")))
            })
            .transpose()?;
        let tune_seeds = match o.get("tune_seeds") {
            None => None,
            Some(t) => {
                let f = |n: &str| t.get(n).and_then(Value::as_u64);
                match (f("first"), f("last")) {
                    (Some(a), Some(b)) if a <= b && t.as_object().is_some_and(|m| m.len() == 2) => {
                        Some((a, b))
                    }
                    _ => {
                        return Err(bad(format!(
                            "\"tune_seeds\" {t} is not {{\"first\": A, \"last\": B}} with A <= B"
                        )))
                    }
                }
            }
        };
        Ok(Self {
            path: path.to_string(),
            algo,
            values,
            tune_seeds,
        })
    }

    /// Checks the file against the study: its learner must be `algo`, and a study seed within
    /// its tuning seeds is refused unless `allow_overlap` (`--allow-seed-overlap`).
    pub fn check_study(
        &self,
        algo: Algo,
        seed: u64,
        allow_overlap: bool,
    ) -> Result<(), OptionError> {
        if let Some(a) = &self.algo {
            if a != algo.as_str() {
                return Err(OptionError::OtherLearner {
                    path: self.path.clone(),
                    file: a.clone(),
                    algo: algo.as_str(),
                });
            }
        }
        if let Some((first, last)) = self.tune_seeds {
            if (first..=last).contains(&seed) && !allow_overlap {
                return Err(OptionError::SeedOverlap {
                    path: self.path.clone(),
                    seed,
                    first,
                    last,
                });
            }
        }
        Ok(())
    }

    /// The file's settings as command-line arguments (`--lambda 0.5`, `--exploration-scale
    /// 3,3`, ...): the same parser and checks then read them as read the flags. `null` is an
    /// option that is off (`max-age: null` is `--no-max-age`; any other is left out).
    pub fn to_argv(&self) -> Result<Vec<String>, OptionError> {
        let mut argv = Vec::new();
        for (k, v) in &self.values {
            let bad = || OptionError::SettingValue {
                path: self.path.clone(),
                key: k.clone(),
                value: v.to_string(),
            };
            let scalar = |x: &Value| -> Option<String> {
                match x {
                    Value::Number(n) => Some(n.to_string()),
                    Value::String(s) => Some(s.clone()),
                    _ => None,
                }
            };
            match (k.as_str(), v) {
                ("max-age", Value::Null) => argv.push("--no-max-age".into()),
                (_, Value::Null) => {}
                ("bandwidths", Value::String(s)) if s == "optimum" => {
                    argv.push("--bandwidths-from=optimum".into());
                }
                ("bandwidths", Value::Object(o)) => {
                    let pilot = o
                        .get("samples")
                        .filter(|_| o.len() == 1)
                        .and_then(|s| s.as_object())
                        .filter(|s| s.len() == 1)
                        .and_then(|s| s.get("pilot"))
                        .and_then(Value::as_u64)
                        .ok_or_else(bad)?;
                    argv.extend([
                        "--bandwidths-from=samples".into(),
                        format!("--bandwidth-pilot={pilot}"),
                    ]);
                }
                // `--flag=value`, so that a negative number is not read as a flag.
                (_, Value::Array(a)) => {
                    let parts: Option<Vec<String>> = a.iter().map(scalar).collect();
                    argv.push(format!("--{k}={}", parts.ok_or_else(bad)?.join(",")));
                }
                (_, x) => argv.push(format!("--{k}={}", scalar(x).ok_or_else(bad)?)),
            }
        }
        Ok(argv)
    }
}

/// Why a learner option, its resolution or a settings file was refused. Flags are named as a
/// user types them (`--creps-window`).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum OptionError {
    /// An option given for a learner it does not apply to.
    NotApplicable {
        /// The flag (`--lambda`).
        flag: String,
        /// The learner chosen.
        algo: &'static str,
        /// The settings file it came from (`None`: the command line).
        file: Option<String>,
    },
    /// A value outside its range.
    OutOfRange {
        /// The flag.
        flag: &'static str,
        /// The allowed range, as the docs spell it (`between 2 and 100000`).
        range: String,
        /// The value given.
        got: String,
    },
    /// A per-dimension list of the wrong length.
    WrongLength {
        /// The flag.
        flag: &'static str,
        /// The task's dimension.
        expected: usize,
        /// What each value is for (`one per state dimension`).
        what: &'static str,
        /// The number given.
        got: usize,
    },
    /// A value that does not parse (`--eviction`).
    Unparsable {
        /// The flag.
        flag: &'static str,
        /// The value given.
        value: String,
        /// What it should look like.
        expected: &'static str,
    },
    /// Two options that cannot go together, or an option this study cannot take; the message
    /// names the flags.
    Conflict(String),
    /// A settings file that cannot be read or has the wrong shape.
    SettingsFile {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// Keys of a settings file's `"settings"` that are no learner's option.
    UnknownSettings {
        /// The file.
        path: String,
        /// The keys.
        keys: Vec<String>,
    },
    /// A setting whose value is not one its flag takes.
    SettingValue {
        /// The file.
        path: String,
        /// The key.
        key: String,
        /// The value, as JSON.
        value: String,
    },
    /// A settings file for another learner.
    OtherLearner {
        /// The file.
        path: String,
        /// The learner the file is for.
        file: String,
        /// The learner chosen (`--algo`).
        algo: &'static str,
    },
    /// A value from a settings file that its flag's checks refuse.
    InFile {
        /// The file.
        path: String,
        /// The check's error (it names the flag).
        error: Box<OptionError>,
    },
    /// A study seed among the seeds the settings were tuned on.
    SeedOverlap {
        /// The file.
        path: String,
        /// The study's `--seed`.
        seed: u64,
        /// The first tuning seed.
        first: u64,
        /// The last tuning seed.
        last: u64,
    },
}

impl fmt::Display for OptionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotApplicable { flag, algo, file } => match file {
                None => write!(f, "{flag} does not apply to --algo {algo}"),
                Some(p) => write!(
                    f,
                    "--settings {p}: {} ({flag}) does not apply to --algo {algo}",
                    flag.trim_start_matches('-')
                ),
            },
            Self::OutOfRange { flag, range, got } => {
                write!(f, "{flag} must be {range}, got {got}")
            }
            Self::WrongLength {
                flag,
                expected,
                what,
                got,
            } => write!(
                f,
                "{flag} takes {expected} comma-separated values ({what}), got {got}"
            ),
            Self::Unparsable {
                flag,
                value,
                expected,
            } => write!(f, "{flag} {value:?}: expected {expected}"),
            Self::Conflict(m) => f.write_str(m),
            Self::SettingsFile { path, why } => write!(f, "--settings {path}: {why}"),
            Self::UnknownSettings { path, keys } => write!(
                f,
                "--settings {path}: unknown settings {} (no learner has such an option)",
                keys.join(", ")
            ),
            Self::SettingValue { path, key, value } => write!(
                f,
                "--settings {path}: setting {key:?} has value {value}, which --{key} does not take"
            ),
            Self::OtherLearner { path, file, algo } => write!(
                f,
                "--settings {path} holds the settings of --algo {file}, but this study runs --algo {algo}"
            ),
            Self::InFile { path, error } => write!(f, "--settings {path}: {error}"),
            Self::SeedOverlap {
                path,
                seed,
                first,
                last,
            } => write!(
                f,
                "--seed {seed} lies within the seeds --settings {path} was tuned on ({first}..={last}): evaluate on other seeds, or pass --allow-seed-overlap"
            ),
        }
    }
}

impl core::error::Error for OptionError {}

impl OptionError {
    /// The flag a check's error names, if it names one.
    pub fn flag(&self) -> Option<&str> {
        match self {
            Self::OutOfRange { flag, .. }
            | Self::WrongLength { flag, .. }
            | Self::Unparsable { flag, .. } => Some(flag),
            Self::NotApplicable { flag, .. } => Some(flag),
            _ => None,
        }
    }
}

impl From<OptionError> for String {
    fn from(e: OptionError) -> Self {
        e.to_string()
    }
}

/// `v` if it is a positive finite number, else an error naming `flag`.
pub fn positive(flag: &'static str, v: f64) -> Result<f64, OptionError> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(OptionError::OutOfRange {
            flag,
            range: "a positive finite number".into(),
            got: v.to_string(),
        })
    }
}

/// `v` if it has `len` values (`what` says what each is for), each positive and finite.
pub fn positive_list(
    flag: &'static str,
    v: &[f64],
    len: usize,
    what: &'static str,
) -> Result<Vec<f64>, OptionError> {
    if v.len() != len {
        return Err(OptionError::WrongLength {
            flag,
            expected: len,
            what,
            got: v.len(),
        });
    }
    for &x in v {
        positive(flag, x)?;
    }
    Ok(v.to_vec())
}

/// `v` if it lies in `lo..=hi`, else an error naming `flag` and the range.
pub fn within<T: PartialOrd + fmt::Display + Copy>(
    flag: &'static str,
    v: T,
    lo: T,
    hi: T,
) -> Result<T, OptionError> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(OptionError::OutOfRange {
            flag,
            range: format!("between {lo} and {hi}"),
            got: v.to_string(),
        })
    }
}

/// `v` if it is at least 1, else an error naming `flag`.
pub fn at_least_one<T: PartialOrd + fmt::Display + Copy + From<u8>>(
    flag: &'static str,
    v: T,
) -> Result<T, OptionError> {
    if v >= T::from(1) {
        Ok(v)
    } else {
        Err(OptionError::OutOfRange {
            flag,
            range: "at least 1".into(),
            got: v.to_string(),
        })
    }
}

/// A JSON value of a serialisable option value (enums as their kebab-case names).
pub fn json<T: Serialize>(x: &T) -> Value {
    // Numbers, strings, lists and unit enums only: this cannot fail.
    serde_json::to_value(x).unwrap_or_default()
}
