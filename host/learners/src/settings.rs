//! `--algo` and every learner's flag group, and the one route a setting takes to a learner
//! ([`crate::options`] describes it): [`LearnerArgs::resolve`].

use crate::ccmaes::CcmaesArgs;
use crate::creps::CrepsArgs;
use crate::crkr::CrkrArgs;
use crate::fd::FdArgs;
use crate::gpr::GprArgs;
use crate::options::{json, positive_list, OptionError, Setting, Settings, SettingsFile, Source};
use crate::rwr::RwrArgs;
use crate::{Algo, LearnerSpec};
use clap::Parser;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};

/// Flags shared by several learners: the exploration scale (CrKR's σ(s) multiplier, RWR's and
/// C-REPS's σ₀ scale; FD explores by its perturbations and takes none).
#[derive(clap::Args, Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct SharedArgs {
    /// Per meta-parameter multiplier of the exploration σ: CrKR's σ(s), RWR's and C-REPS's σ₀
    /// [default: the task's].
    #[arg(long, value_delimiter = ',', alias = "exploration")]
    pub exploration_scale: Option<Vec<f64>>,
}

impl SharedArgs {
    fn given(&self) -> [(&'static str, bool); 1] {
        [("--exploration-scale", self.exploration_scale.is_some())]
    }

    fn over(&self, file: &Self) -> Self {
        Self {
            exploration_scale: self
                .exploration_scale
                .clone()
                .or_else(|| file.exploration_scale.clone()),
        }
    }

    fn apply(&self, spec: &mut LearnerSpec, meta_dim: usize) -> Result<(), OptionError> {
        if let Some(e) = &self.exploration_scale {
            let e = positive_list("--exploration-scale", e, meta_dim, "one per meta-parameter")?;
            spec.crkr.exploration_scale = e.clone();
            spec.rwr.sigma_scale = e.clone();
            spec.creps.sigma_scale = e.clone();
            spec.ccmaes.sigma_scale = e;
        }
        Ok(())
    }

    fn describe(spec: &LearnerSpec, out: &mut Vec<(&'static str, Value)>) {
        let e = match spec.algo {
            Algo::Fd => return,
            Algo::Rwr => &spec.rwr.sigma_scale,
            Algo::Creps => &spec.creps.sigma_scale,
            Algo::Ccmaes => &spec.ccmaes.sigma_scale,
            _ => &spec.crkr.exploration_scale,
        };
        out.push(("exploration-scale", json(e)));
    }
}

/// The learner and its options: `--algo` and each learner's flag group (the learner's file
/// owns it). No option has a clap default: [`LearnerArgs::resolve`] applies the given ones over
/// the task's tuned spec and a settings file's.
#[derive(clap::Args, Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerArgs {
    /// Learner.
    #[arg(long, value_enum, default_value = "crkr")]
    pub algo: Algo,
    /// CrKR's options (and the GPR learners' teacher's).
    #[command(flatten)]
    pub crkr: CrkrArgs,
    /// Options shared by several learners.
    #[command(flatten)]
    pub shared: SharedArgs,
    /// RWR's options.
    #[command(flatten)]
    pub rwr: RwrArgs,
    /// FD's options.
    #[command(flatten)]
    pub fd: FdArgs,
    /// The GPR learners' options.
    #[command(flatten)]
    pub gpr: GprArgs,
    /// C-REPS's options.
    #[command(flatten)]
    pub creps: CrepsArgs,
    /// C-CMA-ES's options.
    #[command(flatten)]
    pub ccmaes: CcmaesArgs,
}

/// A settings file's options, parsed as the flags are.
#[derive(Parser, Debug)]
#[command(name = "settings", no_binary_name = true)]
struct FileArgs {
    #[command(flatten)]
    learner: LearnerArgs,
}

/// The flags that make up the setting `key` (a flag without `--`, but for the kernel widths,
/// three flags, and the forgetting window, two).
fn setting_of(flag: &'static str) -> &'static str {
    match flag {
        "--bandwidths-from" | "--bandwidth-pilot" => "bandwidths",
        "--no-max-age" => "max-age",
        f => f.trim_start_matches('-'),
    }
}

impl LearnerArgs {
    /// Every flag of every group, as typed, with whether it was given.
    fn given(&self) -> Vec<(&'static str, bool)> {
        let mut v = Vec::new();
        v.extend(self.crkr.given());
        v.extend(self.shared.given());
        v.extend(self.rwr.given());
        v.extend(self.fd.given());
        v.extend(self.gpr.given());
        v.extend(self.creps.given());
        v.extend(self.ccmaes.given());
        v
    }

    /// Whether `flag` applies to `algo` (`rwr_buffer`: `--rwr-set buffer`).
    fn applies(flag: &str, algo: Algo, rwr_buffer: bool) -> bool {
        match flag {
            "--exploration-scale" => algo != Algo::Fd,
            f if f.starts_with("--rwr-") => algo == Algo::Rwr,
            f if f.starts_with("--creps-") => algo == Algo::Creps,
            f if f.starts_with("--ccmaes-") => algo == Algo::Ccmaes,
            f if f.starts_with("--fd-") => algo == Algo::Fd,
            "--gp-noise" | "--teacher-shots" => GprArgs::applies(flag, algo),
            f => CrkrArgs::applies(f, algo, rwr_buffer),
        }
    }

    /// Every settings key a learner may have (the flags without `--`, the widths and the
    /// window as one key each).
    fn keys() -> BTreeSet<&'static str> {
        let none = Self {
            algo: Algo::Crkr,
            crkr: CrkrArgs::default(),
            shared: SharedArgs::default(),
            rwr: RwrArgs::default(),
            fd: FdArgs::default(),
            gpr: GprArgs::default(),
            creps: CrepsArgs::default(),
            ccmaes: CcmaesArgs::default(),
        };
        none.given()
            .into_iter()
            .map(|(f, _)| setting_of(f))
            .collect()
    }

    /// The options of a settings file, checked for unknown keys and values its flags refuse.
    fn from_file(file: &SettingsFile) -> Result<Self, OptionError> {
        let keys = Self::keys();
        let unknown: Vec<String> = file
            .values
            .keys()
            .filter(|k| !keys.contains(k.as_str()))
            .cloned()
            .collect();
        if !unknown.is_empty() {
            return Err(OptionError::UnknownSettings {
                path: file.path.clone(),
                keys: unknown,
            });
        }
        let argv = file.to_argv()?;
        let parsed = FileArgs::try_parse_from(&argv).map_err(|e| OptionError::SettingsFile {
            path: file.path.clone(),
            why: e
                .render()
                .to_string()
                .lines()
                .next()
                .unwrap_or("")
                .trim_start_matches("error: ")
                .to_string(),
        })?;
        Ok(parsed.learner)
    }

    /// These flags over a settings file's options (a flag wins; each group's `over`).
    fn over(&self, file: &Self) -> Self {
        Self {
            algo: self.algo,
            crkr: self.crkr.over(&file.crkr),
            shared: self.shared.over(&file.shared),
            rwr: self.rwr.over(&file.rwr),
            fd: self.fd.over(&file.fd),
            gpr: self.gpr.over(&file.gpr),
            creps: self.creps.over(&file.creps),
            ccmaes: self.ccmaes.over(&file.ccmaes),
        }
    }

    /// The one route ([`crate::options`]): the learner spec of `--algo` from `task` (the task's
    /// tuned defaults, themselves over the learner's own), a settings file's options over them,
    /// these flags over those, each checked by its learner's group. `state_dim`/`meta_dim` size
    /// the per-dimension lists. An option for another learner is refused, naming the flag and
    /// the learner (and the file, if it came from one).
    pub fn resolve(
        &self,
        task: LearnerSpec,
        file: Option<&SettingsFile>,
        state_dim: usize,
        meta_dim: usize,
    ) -> Result<Resolved, OptionError> {
        let from_file = match file {
            Some(f) => Some((f, Self::from_file(f)?)),
            None => None,
        };
        let merged = match &from_file {
            Some((_, fa)) => self.over(fa),
            None => self.clone(),
        };
        let algo = self.algo;
        let rwr_buffer = algo == Algo::Rwr && merged.rwr.buffer();
        for (flag, given) in self.given() {
            if given && !Self::applies(flag, algo, rwr_buffer) {
                return Err(OptionError::NotApplicable {
                    flag: flag.into(),
                    algo: algo.as_str(),
                    file: None,
                });
            }
        }
        if let Some((f, fa)) = &from_file {
            for (flag, given) in fa.given() {
                if given && !Self::applies(flag, algo, rwr_buffer) {
                    return Err(OptionError::NotApplicable {
                        flag: flag.into(),
                        algo: algo.as_str(),
                        file: Some(f.path.clone()),
                    });
                }
            }
        }
        let flags: BTreeSet<&'static str> = self
            .given()
            .into_iter()
            .filter(|g| g.1)
            .map(|g| setting_of(g.0))
            .collect();
        let file_keys: BTreeSet<String> = from_file
            .map(|(f, _)| f.values.keys().cloned().collect())
            .unwrap_or_default();
        // A check's error on a value that came from the file names the file too.
        let in_file = |e: OptionError| match (file, e.flag()) {
            (Some(f), Some(flag))
                if file_keys.contains(flag.trim_start_matches('-'))
                    && !flags.contains(flag.trim_start_matches('-')) =>
            {
                OptionError::InFile {
                    path: f.path.clone(),
                    error: Box::new(e),
                }
            }
            _ => e,
        };
        let mut spec = task;
        spec.algo = algo;
        merged.crkr.apply(&mut spec, state_dim).map_err(in_file)?;
        merged.shared.apply(&mut spec, meta_dim).map_err(in_file)?;
        merged.rwr.apply(&mut spec).map_err(in_file)?;
        merged.fd.apply(&mut spec.fd).map_err(in_file)?;
        merged.gpr.apply(&mut spec.gpr).map_err(in_file)?;
        merged.creps.apply(&mut spec.creps).map_err(in_file)?;
        merged.ccmaes.apply(&mut spec.ccmaes).map_err(in_file)?;
        Ok(Resolved {
            spec,
            merged,
            flags,
            file_keys,
            paper_buffer: false,
        })
    }
}

/// A resolved learner: its spec and where each setting came from. The task command then
/// settles the widths ([`Resolved::settle_bandwidths`]) and the paper's buffer
/// ([`Resolved::apply_buffer`]), and writes [`Resolved::settings`] into `summary.json`.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// The learner and all its options.
    pub spec: LearnerSpec,
    /// The options as given: the flags over the settings file's.
    pub merged: LearnerArgs,
    flags: BTreeSet<&'static str>,
    file_keys: BTreeSet<String>,
    paper_buffer: bool,
}

impl Resolved {
    /// [`CrkrArgs::settle_bandwidths`] of the given options, for a task with or without a
    /// per-state optimum.
    pub fn settle_bandwidths(&mut self, has_optimum: bool) -> Result<(), OptionError> {
        self.merged
            .crkr
            .settle_bandwidths(&mut self.spec, has_optimum)
    }

    /// [`CrkrArgs::apply_buffer`] of the given options; returns whether the paper's buffer is
    /// used.
    pub fn apply_buffer(&mut self, episodes: u64, demos: usize) -> Result<bool, OptionError> {
        self.paper_buffer = self
            .merged
            .crkr
            .apply_buffer(&mut self.spec, episodes, demos)?;
        Ok(self.paper_buffer)
    }

    /// Whether the flag `flag` (as typed) or, for the widths, any of their three flags was
    /// given on the command line.
    pub fn flag_given(&self, flag: &'static str) -> bool {
        self.flags.contains(setting_of(flag))
    }

    /// Marks `key` as set by a flag that is not the option's own (`scalar` by `--via`).
    pub fn set_by_flag(&mut self, key: &'static str) {
        self.flags.insert(key);
    }

    /// The settings of the chosen learner in `summary.json`'s form ([`crate::options`]): each
    /// option's value as its flag takes it, and its source: `flag`, else `file`, else
    /// `schedule` for widths the samples schedule chooses, else `task` where the task's tuned
    /// default differs from the learner's own, else `default`. With the paper's buffer, its
    /// capacity, eviction and window have the source of `buffer`.
    pub fn settings(&self) -> Settings {
        let mine = describe(&self.spec, self.paper_buffer);
        let own: BTreeMap<_, _> = describe(&LearnerSpec::own_defaults(self.spec.algo), false)
            .into_iter()
            .collect();
        let source = |key: &str, value: &Value| {
            if self.flags.contains(key) {
                Source::Flag
            } else if self.file_keys.contains(key) {
                Source::File
            } else if key == "bandwidths" && value.get("samples").is_some() {
                Source::Schedule
            } else if own.get(key) == Some(value) {
                Source::Default
            } else {
                Source::Task
            }
        };
        let buffer_source = mine
            .iter()
            .find(|(k, _)| *k == "buffer")
            .map(|(k, v)| source(k, v));
        let mut out = BTreeMap::new();
        for (key, value) in &mine {
            let s = match (key, buffer_source) {
                (&("capacity" | "eviction" | "max-age"), Some(b)) if self.paper_buffer => b,
                _ => source(key, value),
            };
            out.insert(
                key.to_string(),
                Setting {
                    value: value.clone(),
                    source: s,
                },
            );
        }
        Settings(out)
    }
}

/// Every setting of `spec`'s learner as its flag takes it, from each group's `describe`.
fn describe(spec: &LearnerSpec, paper_buffer: bool) -> Vec<(&'static str, Value)> {
    let mut out = Vec::new();
    CrkrArgs::describe(spec, paper_buffer, &mut out);
    SharedArgs::describe(spec, &mut out);
    match spec.algo {
        Algo::Rwr => RwrArgs::describe(spec, &mut out),
        Algo::Fd => FdArgs::describe(&spec.fd, &mut out),
        Algo::Creps => CrepsArgs::describe(&spec.creps, &mut out),
        Algo::Ccmaes => CcmaesArgs::describe(&spec.ccmaes, &mut out),
        Algo::GprPrior | Algo::GprFinal => GprArgs::describe(&spec.gpr, spec.algo, &mut out),
        Algo::Crkr => {}
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::options::Source;

    /// The learner options of a command line (without the program name).
    fn args(argv: &[&str]) -> LearnerArgs {
        FileArgs::try_parse_from(argv).expect("parses").learner
    }

    fn resolve(argv: &[&str], file: Option<&SettingsFile>) -> Result<Resolved, OptionError> {
        let a = args(argv);
        let task = LearnerSpec::own_defaults(a.algo);
        a.resolve(task, file, 2, 2)
    }

    fn message(argv: &[&str]) -> String {
        match resolve(argv, None) {
            Ok(_) => panic!("{argv:?} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    fn file(json: serde_json::Value) -> SettingsFile {
        SettingsFile::from_json("f.json", &json).expect("a settings file")
    }

    #[test]
    fn each_group_checks_its_bounds_naming_the_flag_as_typed() {
        for (argv, want) in [
            (
                &["--algo", "creps", "--creps-window", "1"][..],
                "--creps-window must be between 2 and 100000, got 1",
            ),
            (
                &["--algo", "creps", "--creps-epsilon", "0"],
                "--creps-epsilon must be a positive",
            ),
            (
                &["--algo", "creps", "--creps-update-every", "0"],
                "--creps-update-every must be at least 1, got 0",
            ),
            (
                &["--lambda=-1"],
                "--lambda must be a positive finite number, got -1",
            ),
            (
                &["--capacity", "1"],
                "--capacity must be between 2 and 4096, got 1",
            ),
            (
                &["--bandwidths", "0.3"],
                "--bandwidths takes 2 comma-separated values",
            ),
            (
                &["--eviction", "local:0"],
                "--eviction \"local:0\": expected oldest",
            ),
            (
                &["--active", "1"],
                "--active must be between 2 and 1024, got 1",
            ),
            (&["--max-age", "0"], "--max-age must be at least 1, got 0"),
            (
                &["--bandwidth-pilot", "0"],
                "--bandwidth-pilot must be between 1 and",
            ),
            (
                &["--bandwidths", "0.3,0.3", "--bandwidth-pilot", "9"],
                "--bandwidth-pilot needs --bandwidths-from samples",
            ),
            (
                &["--exploration-scale", "1,2,3"],
                "--exploration-scale takes 2 comma-separated values",
            ),
            (
                &["--algo", "rwr", "--rwr-decay", "1.5"],
                "--rwr-decay must be in (0, 1], got 1.5",
            ),
            (
                &["--algo", "rwr", "--rwr-beta=-1"],
                "--rwr-beta must be a finite number >= 0",
            ),
            (
                &["--algo", "rwr", "--rwr-set", "buffer", "--rwr-window", "5"],
                "--rwr-window does not apply to --rwr-set buffer",
            ),
            (
                &["--algo", "fd", "--fd-alpha", "NaN"],
                "--fd-alpha must be a positive finite number, got NaN",
            ),
            (
                &["--algo", "gpr-final", "--teacher-shots", "0"],
                "--teacher-shots must be between 1 and 100000000, got 0",
            ),
            (
                &["--algo", "gpr-prior", "--gp-noise", "inf"],
                "--gp-noise must be a positive finite number",
            ),
        ] {
            let m = message(argv);
            assert!(m.contains(want), "{argv:?}: {m}");
        }
    }

    #[test]
    fn an_option_of_another_learner_is_refused_naming_flag_and_learner() {
        for (argv, flag, algo) in [
            (
                &["--algo", "creps", "--lambda", "0.3"][..],
                "--lambda",
                "creps",
            ),
            (
                &["--algo", "fd", "--exploration-scale", "1,1"],
                "--exploration-scale",
                "fd",
            ),
            (&["--creps-window", "10"], "--creps-window", "crkr"),
            (
                &["--algo", "gpr-prior", "--teacher-shots", "5"],
                "--teacher-shots",
                "gpr-prior",
            ),
            (&["--algo", "rwr", "--capacity", "50"], "--capacity", "rwr"),
            (
                &["--algo", "gpr-final", "--active", "4"],
                "--active",
                "gpr-final",
            ),
        ] {
            assert_eq!(
                message(argv),
                format!("{flag} does not apply to --algo {algo}")
            );
        }
        // RWR's buffer takes CrKR's buffer shape.
        assert!(resolve(
            &["--algo", "rwr", "--rwr-set", "buffer", "--capacity", "50"],
            None
        )
        .is_ok());
    }

    /// A study's settings, given back as a settings file over any task's defaults, give the
    /// same learner: the values are what the flags take.
    #[test]
    fn settings_read_back_give_the_same_learner() {
        for argv in [
            &[
                "--lambda",
                "0.25",
                "--eviction",
                "local:4",
                "--max-age",
                "7",
                "--active",
                "3",
            ][..],
            &[
                "--bandwidths-from",
                "samples",
                "--bandwidth-pilot",
                "50",
                "--prior",
                "zero",
            ],
            &[
                "--bandwidths",
                "0.2,0.7",
                "--variance",
                "box",
                "--accept",
                "all",
                "--scalar",
                "f32",
            ],
            &[
                "--bandwidths-from",
                "optimum",
                "--exploration-scale",
                "2,0.5",
            ],
            &[
                "--algo",
                "rwr",
                "--rwr-set",
                "buffer",
                "--capacity",
                "30",
                "--eviction",
                "local:5",
            ],
            &[
                "--algo",
                "rwr",
                "--rwr-window",
                "77",
                "--rwr-beta",
                "3",
                "--rwr-ridge",
                "1e-6",
            ],
            &[
                "--algo",
                "fd",
                "--fd-alpha",
                "3",
                "--fd-epsilon",
                "0.2",
                "--fd-max-step",
                "1",
            ],
            &[
                "--algo",
                "gpr-final",
                "--gp-noise",
                "0.3",
                "--teacher-shots",
                "77",
            ],
            &[
                "--algo",
                "creps",
                "--creps-epsilon",
                "0.5",
                "--creps-window",
                "400",
                "--creps-features",
                "affine",
            ],
        ] {
            let r = resolve(argv, None).expect("resolves");
            let s = r.settings();
            let f = file(serde_json::json!({ "settings": s.to_json() }));
            let a = args(if argv[0] == "--algo" { &argv[..2] } else { &[] });
            let mut task = LearnerSpec::own_defaults(a.algo);
            task.crkr.capacity = 9;
            task.crkr.lambda = 3.0;
            task.rwr.beta = 1.0;
            task.creps.epsilon = 9.0;
            let back = a.resolve(task, Some(&f), 2, 2).expect("reads back");
            // The chosen learner's options (the others' keep the task's values).
            let chosen = |x: &LearnerSpec| match x.algo {
                Algo::Rwr => format!("{:?}", x.rwr),
                Algo::Fd => format!("{:?}", x.fd),
                Algo::Creps => format!("{:?}", x.creps),
                _ => format!("{:?} {:?} {} {:?}", x.crkr, x.gpr, x.cv, x.scalar),
            };
            assert_eq!(chosen(&back.spec), chosen(&r.spec), "{argv:?}");
            let b = back.settings();
            for (k, v) in &s.0 {
                assert_eq!(b.get(k).map(|x| &x.value), Some(&v.value), "{argv:?} {k}");
                assert_eq!(
                    b.get(k).map(|x| x.source),
                    Some(Source::File),
                    "{argv:?} {k}"
                );
            }
        }
    }

    #[test]
    fn a_flag_wins_over_the_file_and_the_file_over_the_task() {
        let f = file(serde_json::json!({ "settings": {
            "lambda": { "value": 2.0, "source": "task" },
            "capacity": { "value": 30 },
            "bandwidths": { "value": { "samples": { "pilot": 50 } } },
        }}));
        let mut task = LearnerSpec::own_defaults(Algo::Crkr);
        task.crkr.eviction = metaprim_core::crkr::Eviction::Oldest;
        let r = args(&["--lambda", "0.7", "--bandwidth-pilot", "80"])
            .resolve(task, Some(&f), 2, 2)
            .unwrap();
        assert_eq!(r.spec.crkr.lambda, 0.7);
        assert_eq!(r.spec.crkr.capacity, 30);
        assert_eq!(r.spec.crkr.bandwidth_pilot, Some(80));
        let s = r.settings();
        let src = |k: &str| s.get(k).unwrap().source;
        assert_eq!(src("lambda"), Source::Flag);
        assert_eq!(src("capacity"), Source::File);
        assert_eq!(src("bandwidths"), Source::Flag);
        assert_eq!(src("eviction"), Source::Task);
        assert_eq!(src("prior"), Source::Default);
        assert_eq!(s.get("eviction").unwrap().value, "oldest");
        // --bandwidths replaces the file's schedule: one setting.
        let r = args(&["--bandwidths", "0.4,0.4"])
            .resolve(LearnerSpec::own_defaults(Algo::Crkr), Some(&f), 2, 2)
            .unwrap();
        assert_eq!(r.spec.crkr.bandwidth_pilot, None);
        assert_eq!(
            r.settings().get("bandwidths").unwrap().value,
            serde_json::json!([0.4, 0.4])
        );
        // The task's samples schedule is the source `schedule`.
        let mut task = LearnerSpec::own_defaults(Algo::Crkr);
        task.crkr.bandwidth_pilot = Some(200);
        let r = args(&[]).resolve(task, None, 2, 2).unwrap();
        assert_eq!(
            r.settings().get("bandwidths").unwrap().source,
            Source::Schedule
        );
    }

    #[test]
    fn a_file_is_refused_for_unknown_keys_bad_values_other_learners_and_tuning_seeds() {
        let e = args(&[])
            .resolve(
                LearnerSpec::own_defaults(Algo::Crkr),
                Some(&file(serde_json::json!({ "settings": {
                    "lambda": { "value": 1 }, "lamda": { "value": 1 }, "zeta": { "value": 1 } } }))),
                2,
                2,
            )
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "--settings f.json: unknown settings lamda, zeta (no learner has such an option)"
        );
        let f = file(serde_json::json!({ "settings": { "creps-window": { "value": 1 } } }));
        let e = args(&["--algo", "creps"])
            .resolve(LearnerSpec::own_defaults(Algo::Creps), Some(&f), 2, 2)
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--settings f.json: --creps-window must be between 2"),
            "{e}"
        );
        let e = args(&[])
            .resolve(LearnerSpec::own_defaults(Algo::Crkr), Some(&f), 2, 2)
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("creps-window (--creps-window) does not apply to --algo crkr"),
            "{e}"
        );
        let f = file(serde_json::json!({ "settings": { "lambda": { "value": [1, 2] } } }));
        assert!(args(&[])
            .resolve(LearnerSpec::own_defaults(Algo::Crkr), Some(&f), 2, 2)
            .is_err());
        for bad in [
            serde_json::json!({ "settings": { "lambda": 1 } }),
            serde_json::json!({ "settings": { "lambda": { "value": 1, "why": 2 } } }),
            serde_json::json!({ "settings": { "lambda": { "value": 1, "source": "guess" } } }),
            serde_json::json!({ "lambda": 1 }),
            serde_json::json!({ "settings": {}, "tune_seeds": { "first": 5, "last": 1 } }),
        ] {
            assert!(SettingsFile::from_json("f", &bad).is_err(), "{bad}");
        }
        let f = file(serde_json::json!({ "algo": "creps", "settings": {},
            "tune_seeds": { "first": 1001, "last": 1005 } }));
        assert!(matches!(
            f.check_study(Algo::Crkr, 1, false),
            Err(OptionError::OtherLearner { .. })
        ));
        assert!(matches!(
            f.check_study(Algo::Creps, 1001, false),
            Err(OptionError::SeedOverlap { .. })
        ));
        assert!(f.check_study(Algo::Creps, 1005, true).is_ok());
        assert!(f.check_study(Algo::Creps, 1006, false).is_ok());
        // A summary.json's learner is parameters.learner.algo (its "algo" is the curve's label).
        let f = file(serde_json::json!({ "algo": "crkr-f32", "settings": {},
            "parameters": { "learner": { "algo": "crkr" } } }));
        assert!(f.check_study(Algo::Crkr, 1, false).is_ok());
    }
}
