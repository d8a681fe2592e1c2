//! Supervised GP regression on demonstrations: the baseline of paper Fig. 5.
//!
//! A *teacher* policy (another [`Learner`]) produces the demonstrations: `sample` asks the
//! teacher for γ ~ π_teacher(·|s), and every demonstrated (s, γ) becomes a training point of a
//! standard GP regression (constant mean = mean of the targets, Gaussian kernel, homoscedastic
//! noise σ_n²), refitted whenever `predict` is called after new data. The curve's "shots" are
//! therefore the number of demonstrations. Teachers: the CrKR prior (`gpr-prior`: a CrKR learner
//! holding only the initial example) and the final policy of a CrKR run (`gpr-final`).
//! The GP does not look at the costs: it reproduces its teacher, it cannot improve on it.

use super::gp::DenseFit;
use super::options::{json, positive, within, OptionError};
use super::{ConfigError, LearnError, Learner};
use metaprim_episode::Outcome;

/// GP regression on a teacher's demonstrations.
pub struct Gpr {
    name: String,
    teacher: Box<dyn Learner>,
    bandwidths: Vec<f64>,
    noise: f64,
    states: Vec<Vec<f64>>,
    metas: Vec<Vec<f64>>,
    fit: Option<DenseFit>,
    fallback: Vec<f64>,
}

impl Gpr {
    /// GPR named `name` learning from `teacher`, with kernel `bandwidths` and noise variance
    /// `noise` (> 0). Before any data, predictions are `fallback` (the initial meta-parameters).
    pub fn new(
        name: &str,
        teacher: Box<dyn Learner>,
        bandwidths: Vec<f64>,
        noise: f64,
        fallback: Vec<f64>,
    ) -> Result<Self, LearnError> {
        if !(noise > 0.0 && noise.is_finite()) || bandwidths.iter().any(|h| h.is_nan() || *h <= 0.0)
        {
            return Err(ConfigError::OutOfRange {
                learner: "gpr",
                option: "noise > 0 and bandwidths > 0",
            }
            .into());
        }
        Ok(Self {
            name: name.into(),
            teacher,
            bandwidths,
            noise,
            states: Vec::new(),
            metas: Vec::new(),
            fit: None,
            fallback,
        })
    }
}

impl Learner for Gpr {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn sample(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        self.teacher.sample(state, meta_out)
    }
    fn observe(
        &mut self,
        state: &[f64],
        meta: &[f64],
        _outcome: &Outcome,
    ) -> Result<(), LearnError> {
        self.states.push(state.to_vec());
        self.metas.push(meta.to_vec());
        self.fit = None;
        Ok(())
    }
    fn predict(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        if self.states.is_empty() {
            meta_out.copy_from_slice(&self.fallback);
            return Ok(());
        }
        if self.fit.is_none() {
            let dg = meta_out.len();
            let mut mean = vec![0.0; dg];
            for m in &self.metas {
                for d in 0..dg {
                    mean[d] += m[d] / self.metas.len() as f64;
                }
            }
            let noise = vec![self.noise; self.states.len()];
            self.fit = Some(DenseFit::fit(
                &self.states,
                &self.metas,
                &noise,
                &self.bandwidths,
                &mean,
            )?);
        }
        if let Some(f) = &self.fit {
            f.predict(state, meta_out);
        }
        Ok(())
    }
}

/// Options of the GPR learners.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GprOptions {
    /// Noise variance σ_n² (> 0).
    pub noise: f64,
    /// Shots of the CrKR teacher run of `gpr-final`.
    pub teacher_shots: u64,
}

impl Default for GprOptions {
    fn default() -> Self {
        Self {
            noise: 0.1,
            teacher_shots: 10_000,
        }
    }
}

/// Most shots of gpr-final's CrKR teacher run (`--teacher-shots`): the cannon's own
/// `--shots` bound.
pub const MAX_TEACHER_SHOTS: u64 = 100_000_000;

/// The GPR learners' flags, applied over the task's [`GprOptions`] ([`crate::options`]); their
/// CrKR teacher takes CrKR's flags ([`crate::crkr::CrkrArgs`]).
#[derive(clap::Args, Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct GprArgs {
    /// GPR noise variance σ_n².
    #[arg(long)]
    pub gp_noise: Option<f64>,
    /// Shots of the CrKR teacher run of gpr-final, 1 to 100 000 000.
    #[arg(long)]
    pub teacher_shots: Option<u64>,
}

impl GprArgs {
    /// The flags of this group, as typed, with whether each was given.
    pub fn given(&self) -> [(&'static str, bool); 2] {
        [
            ("--gp-noise", self.gp_noise.is_some()),
            ("--teacher-shots", self.teacher_shots.is_some()),
        ]
    }

    /// Whether flag `flag` of this group applies to `algo`.
    pub fn applies(flag: &str, algo: crate::Algo) -> bool {
        use crate::Algo::{GprFinal, GprPrior};
        match flag {
            "--teacher-shots" => algo == GprFinal,
            _ => matches!(algo, GprPrior | GprFinal),
        }
    }

    /// These flags over a settings file's: a flag wins.
    pub fn over(&self, file: &Self) -> Self {
        Self {
            gp_noise: self.gp_noise.or(file.gp_noise),
            teacher_shots: self.teacher_shots.or(file.teacher_shots),
        }
    }

    /// Applies the given options to `cfg`, checked.
    pub fn apply(&self, cfg: &mut GprOptions) -> Result<(), OptionError> {
        if let Some(v) = self.gp_noise {
            cfg.noise = positive("--gp-noise", v)?;
        }
        if let Some(v) = self.teacher_shots {
            cfg.teacher_shots = within("--teacher-shots", v, 1, MAX_TEACHER_SHOTS)?;
        }
        Ok(())
    }

    /// The GPR settings of `cfg` for `algo` as the flags take them.
    pub fn describe(
        cfg: &GprOptions,
        algo: crate::Algo,
        out: &mut Vec<(&'static str, serde_json::Value)>,
    ) {
        out.push(("gp-noise", json(&cfg.noise)));
        if algo == crate::Algo::GprFinal {
            out.push(("teacher-shots", json(&cfg.teacher_shots)));
        }
    }
}

/// The GPR learners' tunable options for `metaprim tune` ([`crate::space`]): `gp-noise` (the
/// noise variance σ_n² added to the kernel matrix's diagonal, (K + σ_n² I)⁻¹ of GP regression,
/// paper sec. 3.1's comparison; log over 1e-3 to 1). Their CrKR teacher keeps its options.
pub fn space(_opts: &crate::GprOptions) -> Vec<crate::space::Dim> {
    use crate::space::{Dim, Kind, Scale};
    vec![Dim::scalar(
        "gp-noise",
        1e-3,
        1.0,
        Scale::Log,
        Kind::Positive,
    )]
}
