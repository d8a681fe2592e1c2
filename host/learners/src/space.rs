//! Search spaces for tuning a learner (`metaprim tune`, issue 27): which of a learner's options
//! may be tuned, over which range and on which scale.
//!
//! A [`Space`] is a list of [`Dim`]s, one per option, each named by its flag without `--`
//! (`lambda`, `exploration-scale`, `creps-epsilon`, ...), so a drawn value goes to a study as
//! `--NAME VALUE` exactly as a user would type it. Each learner file declares its default space
//! (`crkr::space`, `rwr::space`, `fd::space`, `creps::space`, `gpr::space`, gathered by
//! [`default_space`]) from the task's tuned options, so ranges of per-task quantities (the
//! exploration scale, RWR's σ₀) are around that task's defaults. Options that change what the
//! learner *is* (capacity, eviction, the kernel widths that replace the samples schedule, C-REPS'
//! features) are *structural*: declared, but not searched unless a space file asks for them.
//!
//! Scales: `log` (widths, scales, λ, ε: a draw is uniform in the logarithm), `linear`, `int`
//! (uniform over the integers in the range), `int-log` (an integer, uniform in the logarithm,
//! then rounded), and a list of `choices`. A per-dimension option (`exploration-scale`,
//! `bandwidths`) has one range per dimension and a [`Fill`]: `shared` (the default for the
//! exploration scale) draws one position u in [0, 1] on the scale and puts every dimension at
//! u of its own range, which for ranges proportional to the defaults is one shared multiplier of
//! the default vector; `per-dimension` (the default for the widths) draws each dimension on its
//! own. Drawn reals are rounded to 4 significant digits.
//!
//! A space can be given as a JSON file (`metaprim tune --space FILE`), which replaces the
//! default space: only the options it lists are searched, structural ones included.
//!
//! ```json
//! {
//!   "algo": "creps",
//!   "options": {
//!     "creps-epsilon": { "low": 0.1, "high": 5, "scale": "log" },
//!     "creps-window": { "low": 50, "high": 800, "scale": "int-log" },
//!     "exploration-scale": { "low": 0.5, "high": [8, 8], "scale": "log", "fill": "shared" },
//!     "creps-features": { "choices": ["affine", "quadratic"] }
//!   }
//! }
//! ```
//!
//! `"algo"` is optional (if given it must be the tuned learner). Each option must be one the
//! learner declares; `low` and `high` are finite numbers with `low <= high` (a list option takes
//! one number for every dimension or a list of one per dimension); `log` and `int-log` need
//! `low > 0`; an integer option takes only `int` or `int-log` and integral bounds within the
//! option's own bounds; a choice option takes only `choices`, each one of the values the learner
//! declares. Anything else is a [`SpaceError`] naming the option.

use crate::Algo;
use metaprim_core::crkr::Eviction;
use metaprim_core::Rng;
use serde_json::{json, Map, Value};
use std::fmt;

/// How a numeric option's range is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Uniform in the logarithm (widths, scales, λ, ε); needs `low > 0`.
    Log,
    /// Uniform.
    Linear,
    /// Uniform over the integers in the range.
    Int,
    /// Uniform in the logarithm, rounded to an integer; needs `low > 0`.
    IntLog,
}

impl Scale {
    /// The name in a space file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Log => "log",
            Self::Linear => "linear",
            Self::Int => "int",
            Self::IntLog => "int-log",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "log" => Self::Log,
            "linear" => Self::Linear,
            "int" => Self::Int,
            "int-log" => Self::IntLog,
            _ => return None,
        })
    }

    fn integer(self) -> bool {
        matches!(self, Self::Int | Self::IntLog)
    }

    /// The value at position `u` in [0, 1] of `[low, high]` on this scale (integers rounded).
    fn at(self, low: f64, high: f64, u: f64) -> f64 {
        match self {
            _ if u <= 0.0 => low,
            _ if u >= 1.0 && !self.integer() => high,
            Self::Log => round4((low.ln() + u * (high.ln() - low.ln())).exp()).clamp(low, high),
            Self::Linear => round4(low + u * (high - low)).clamp(low, high),
            // Uniform over the integers low..=high: floor of a uniform on [low, high + 1).
            Self::Int => (low + (u * (high - low + 1.0)).floor()).min(high),
            Self::IntLog => {
                let (a, b) = ((low - 0.5).max(low * 0.5).ln(), (high + 0.5).ln());
                (a + u * (b - a)).exp().round().clamp(low, high)
            }
        }
    }
}

/// `x` to 4 significant digits: a drawn setting reads as a person would write it, and a
/// settings file or a log line gives it exactly.
fn round4(x: f64) -> f64 {
    format!("{x:.3e}").parse().unwrap_or(x)
}

/// How a per-dimension option's dimensions are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fill {
    /// One position on the scale for every dimension (a shared multiplier of proportional
    /// ranges).
    Shared,
    /// Each dimension drawn on its own.
    PerDimension,
}

impl Fill {
    /// The name in a space file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Shared => "shared",
            Self::PerDimension => "per-dimension",
        }
    }
}

/// What values an option takes.
#[derive(Clone, Debug, PartialEq)]
pub enum Range {
    /// A number (or, with `fill`, a list of one number per dimension) in `[low_i, high_i]`.
    Numeric {
        /// Lower bounds, one per dimension (one for a scalar option).
        low: Vec<f64>,
        /// Upper bounds, one per dimension.
        high: Vec<f64>,
        /// The scale of the draw.
        scale: Scale,
        /// For a list option, how its dimensions are drawn; `None` for a scalar option.
        fill: Option<Fill>,
    },
    /// One of these values, each as the flag takes it.
    Choices(Vec<String>),
}

/// One tunable option of a learner.
#[derive(Clone, Debug, PartialEq)]
pub struct Dim {
    /// The flag's name without `--` (`lambda`, `creps-window`).
    pub name: String,
    /// Its range and scale.
    pub range: Range,
    /// Structural (capacity, eviction, a learner's shape): not searched unless a space file
    /// asks.
    pub structural: bool,
    /// What the option accepts at all (a space file's range must stay inside it).
    pub kind: Kind,
}

/// What a flag accepts, whatever range is searched.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// A positive finite number.
    Positive,
    /// A number in `[min, max]`.
    Bounded {
        /// The smallest value the flag takes.
        min: f64,
        /// The largest value the flag takes.
        max: f64,
    },
    /// An integer in `[min, max]`.
    Integer {
        /// The smallest value.
        min: u64,
        /// The largest value.
        max: u64,
    },
    /// A list of `len` positive finite numbers (one per state or meta-parameter dimension).
    PositiveList {
        /// The dimension.
        len: usize,
    },
    /// One of the learner's named values.
    Choice(Vec<String>),
}

/// The options of one learner that may be tuned: what `metaprim tune` draws from.
#[derive(Clone, Debug, PartialEq)]
pub struct Space {
    /// The learner.
    pub algo: Algo,
    /// Its options, in the order they are drawn and written.
    pub dims: Vec<Dim>,
}

/// A drawn setting: the option's name and its value as the flag takes it (JSON: a number, an
/// integer, a list of numbers, or a string).
pub type Setting = (String, Value);

/// Why a space file is unusable.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SpaceError {
    /// Not JSON, or not an object with `"options"`.
    Format(String),
    /// The file is for another learner.
    OtherAlgo {
        /// The file's `"algo"`.
        file: String,
        /// The tuned learner.
        tuned: &'static str,
    },
    /// An option the learner does not declare.
    UnknownOption {
        /// The name given.
        name: String,
        /// The learner.
        algo: &'static str,
        /// The options it declares.
        known: Vec<String>,
    },
    /// A range that is not usable (`why` says how).
    BadRange {
        /// The option.
        name: String,
        /// What is wrong.
        why: String,
    },
    /// A scale the option cannot take.
    BadScale {
        /// The option.
        name: String,
        /// The scale given.
        scale: String,
        /// The scales it takes.
        allowed: &'static str,
    },
    /// A space with nothing to search.
    Empty,
}

impl fmt::Display for SpaceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Format(m) => write!(f, "{m}"),
            Self::OtherAlgo { file, tuned } => write!(
                f,
                "the space is for --algo {file}, but --algo {tuned} is tuned"
            ),
            Self::UnknownOption { name, algo, known } => write!(
                f,
                "option {name:?}: --algo {algo} has no such tunable option (it has {})",
                known.join(", ")
            ),
            Self::BadRange { name, why } => write!(f, "option {name:?}: {why}"),
            Self::BadScale {
                name,
                scale,
                allowed,
            } => write!(
                f,
                "option {name:?}: scale {scale:?} does not apply (it takes {allowed})"
            ),
            Self::Empty => f.write_str("the space has no option to search"),
        }
    }
}

impl std::error::Error for SpaceError {}

impl Dim {
    /// A searched scalar option `name` over `[low, high]` on `scale`.
    pub fn scalar(name: &str, low: f64, high: f64, scale: Scale, kind: Kind) -> Self {
        Self {
            name: name.into(),
            range: Range::Numeric {
                low: vec![low],
                high: vec![high],
                scale,
                fill: None,
            },
            structural: false,
            kind,
        }
    }

    /// A searched list option `name`, dimension i over `[low[i], high[i]]`.
    pub fn list(name: &str, low: Vec<f64>, high: Vec<f64>, scale: Scale, fill: Fill) -> Self {
        let len = low.len();
        Self {
            name: name.into(),
            range: Range::Numeric {
                low,
                high,
                scale,
                fill: Some(fill),
            },
            structural: false,
            kind: Kind::PositiveList { len },
        }
    }

    /// A searched count (episodes, shots): an integer of at least 1, int-log over `[low, high]`.
    pub fn count(name: &str, low: f64, high: f64) -> Self {
        Self::scalar(
            name,
            low,
            high,
            Scale::IntLog,
            Kind::Integer {
                min: 1,
                max: u32::MAX as u64,
            },
        )
    }

    /// A choice among `values` (each as the flag takes it).
    pub fn choices(name: &str, values: &[&str]) -> Self {
        let v: Vec<String> = values.iter().map(|s| s.to_string()).collect();
        Self {
            name: name.into(),
            range: Range::Choices(v.clone()),
            structural: false,
            kind: Kind::Choice(v),
        }
    }

    /// This option, marked structural.
    pub fn structural(mut self) -> Self {
        self.structural = true;
        self
    }

    /// Draws this option's value with `rng` (as the flag takes it).
    fn draw(&self, rng: &mut Rng) -> Value {
        match &self.range {
            Range::Choices(v) => Value::String(v[rng.below(v.len())].clone()),
            Range::Numeric { fill, .. } => {
                let shared = rng.uniform_f64();
                let per_dim = *fill == Some(Fill::PerDimension);
                self.numeric(|i| {
                    if per_dim && i > 0 {
                        rng.uniform_f64()
                    } else {
                        shared
                    }
                })
            }
        }
    }

    /// The value at grid position `u` in [0, 1] (every dimension of a list at `u`).
    fn at(&self, u: f64, choice: usize) -> Value {
        match &self.range {
            Range::Choices(v) => Value::String(v[choice.min(v.len() - 1)].clone()),
            Range::Numeric { .. } => self.numeric(|_| u),
        }
    }

    /// A numeric option's value with dimension i at position `u(i)` of its range.
    fn numeric(&self, mut u: impl FnMut(usize) -> f64) -> Value {
        let Range::Numeric {
            low, high, scale, ..
        } = &self.range
        else {
            return Value::Null;
        };
        let x: Vec<f64> = (0..low.len())
            .map(|i| scale.at(low[i], high[i], u(i)))
            .collect();
        self.value_of(&x, *scale)
    }

    fn value_of(&self, x: &[f64], scale: Scale) -> Value {
        let num = |v: f64| {
            if scale.integer() {
                json!(v as u64)
            } else {
                json!(v)
            }
        };
        if matches!(self.kind, Kind::PositiveList { .. }) {
            Value::Array(x.iter().map(|&v| num(v)).collect())
        } else {
            num(x[0])
        }
    }

    fn to_json(&self) -> Value {
        let mut o = match &self.range {
            Range::Choices(v) => json!({ "choices": v }),
            Range::Numeric {
                low,
                high,
                scale,
                fill,
            } => {
                let one = |v: &[f64]| {
                    if fill.is_some() {
                        json!(v)
                    } else {
                        json!(v[0])
                    }
                };
                let mut o = json!({ "low": one(low), "high": one(high), "scale": scale.as_str() });
                if let Some(f) = fill {
                    o["fill"] = f.as_str().into();
                }
                o
            }
        };
        if self.structural {
            o["structural"] = true.into();
        }
        o
    }
}

/// A value as its flag takes it on the command line: a number as Rust prints it (the shortest
/// text that reads back to the same f64), a list comma-separated, a string as it is.
pub fn flag_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Array(a) => a.iter().map(flag_text).collect::<Vec<_>>().join(","),
        Value::Number(n) => match (n.as_u64(), n.as_f64()) {
            (Some(u), _) => u.to_string(),
            (None, Some(f)) => format!("{f}"),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// An eviction policy as `--eviction` takes it.
pub fn eviction_flag(e: &Eviction<f64>) -> String {
    match e {
        Eviction::Oldest => "oldest".into(),
        Eviction::WorstCost => "worst-cost".into(),
        Eviction::LocalWorst { k } => format!("local:{k}"),
        Eviction::Cell { width } => format!("cell:{width}"),
    }
}

impl Space {
    /// The options that are searched: every non-structural one.
    pub fn searched(&self) -> Self {
        Self {
            algo: self.algo,
            dims: self
                .dims
                .iter()
                .filter(|d| !d.structural)
                .cloned()
                .collect(),
        }
    }

    /// The settings of trial `k` of a random search seeded by `seed`: every option drawn from
    /// its own generator `derive_seed(seed, TUNE, k)`, so trial k is the same whatever the
    /// number of trials.
    pub fn draw(&self, seed: u64, k: u64) -> Vec<Setting> {
        let mut rng = Rng::new(crate::derive_seed(seed, TUNE_STREAM, k));
        self.dims
            .iter()
            .map(|d| (d.name.clone(), d.draw(&mut rng)))
            .collect()
    }

    /// The settings of a full grid of `points` positions per numeric option (spaced evenly on
    /// its scale, both ends included; a list option moves all its dimensions together) and
    /// every value of a choice option, in lexicographic order (the first option slowest).
    pub fn grid(&self, points: usize) -> Vec<Vec<Setting>> {
        let points = points.max(1);
        let mut out: Vec<Vec<Setting>> = vec![Vec::new()];
        for d in &self.dims {
            let n = match &d.range {
                Range::Choices(v) => v.len(),
                Range::Numeric { .. } => points,
            };
            let mut next = Vec::with_capacity(out.len() * n);
            for s in &out {
                for i in 0..n {
                    let u = if n == 1 {
                        0.5
                    } else {
                        i as f64 / (n - 1) as f64
                    };
                    let mut s = s.clone();
                    s.push((d.name.clone(), d.at(u, i)));
                    next.push(s);
                }
            }
            out = next;
        }
        out
    }

    /// The number of grid points [`Space::grid`] gives, saturating.
    pub fn grid_len(&self, points: usize) -> usize {
        self.dims.iter().fold(1usize, |n, d| {
            n.saturating_mul(match &d.range {
                Range::Choices(v) => v.len(),
                Range::Numeric { .. } => points.max(1),
            })
        })
    }

    /// The space as a space file writes it (`tuned.json`'s `"space"`).
    pub fn to_json(&self) -> Value {
        let mut o = Map::new();
        for d in &self.dims {
            o.insert(d.name.clone(), d.to_json());
        }
        json!({ "algo": self.algo.as_str(), "options": o })
    }

    /// Reads a space file's text (module docs) for the learner whose declared options are
    /// `declared` (its [`default_space`], structural options included): the file's options,
    /// checked against what each flag accepts, in the order the learner declares them.
    pub fn from_json(text: &str, declared: &Space) -> Result<Self, SpaceError> {
        let v: Value =
            serde_json::from_str(text).map_err(|e| SpaceError::Format(format!("not JSON: {e}")))?;
        let obj = v
            .as_object()
            .ok_or_else(|| SpaceError::Format("expected a JSON object".into()))?;
        for k in obj.keys() {
            if k != "algo" && k != "options" {
                return Err(SpaceError::Format(format!(
                    "unknown key {k:?} (a space file has \"algo\" and \"options\")"
                )));
            }
        }
        match obj.get("algo") {
            None => {}
            Some(Value::String(a)) if a == declared.algo.as_str() => {}
            Some(a) => {
                return Err(SpaceError::OtherAlgo {
                    file: flag_text(a),
                    tuned: declared.algo.as_str(),
                })
            }
        }
        let opts = obj
            .get("options")
            .and_then(Value::as_object)
            .ok_or_else(|| SpaceError::Format("expected \"options\": an object".into()))?;
        let known: Vec<String> = declared.dims.iter().map(|d| d.name.clone()).collect();
        for name in opts.keys() {
            if !known.contains(name) {
                return Err(SpaceError::UnknownOption {
                    name: name.clone(),
                    algo: declared.algo.as_str(),
                    known,
                });
            }
        }
        let mut dims = Vec::new();
        for d in &declared.dims {
            if let Some(spec) = opts.get(&d.name) {
                dims.push(parse_dim(d, spec)?);
            }
        }
        if dims.is_empty() {
            return Err(SpaceError::Empty);
        }
        Ok(Self {
            algo: declared.algo,
            dims,
        })
    }
}

/// Stream tag of the tuning draws ([`crate::derive_seed`]; the episode crate's tags end at 6,
/// the tasks' at 12).
pub const TUNE_STREAM: u64 = 27;

fn parse_dim(d: &Dim, spec: &Value) -> Result<Dim, SpaceError> {
    let name = d.name.clone();
    let bad = |why: String| SpaceError::BadRange {
        name: name.clone(),
        why,
    };
    let o = spec.as_object().ok_or_else(|| {
        bad("expected an object ({\"low\", \"high\", \"scale\"} or {\"choices\"})".into())
    })?;
    for k in o.keys() {
        if !["low", "high", "scale", "fill", "choices"].contains(&k.as_str()) {
            return Err(bad(format!(
                "unknown key {k:?} (low, high, scale, fill, choices)"
            )));
        }
    }
    if let Kind::Choice(allowed) = &d.kind {
        if o.contains_key("low") || o.contains_key("high") || o.contains_key("scale") {
            return Err(SpaceError::BadScale {
                name,
                scale: o
                    .get("scale")
                    .map(flag_text)
                    .unwrap_or_else(|| "low/high".into()),
                allowed: "choices",
            });
        }
        let c = o
            .get("choices")
            .and_then(Value::as_array)
            .filter(|c| !c.is_empty())
            .ok_or_else(|| bad("expected \"choices\": a non-empty list".into()))?;
        let mut v = Vec::new();
        for x in c {
            let s = flag_text(x);
            if !allowed.contains(&s) {
                return Err(bad(format!(
                    "choice {s:?} is not one of {}",
                    allowed.join(", ")
                )));
            }
            v.push(s);
        }
        return Ok(Dim {
            range: Range::Choices(v),
            structural: d.structural,
            ..d.clone()
        });
    }
    if o.contains_key("choices") {
        return Err(bad("takes low, high and scale, not choices".into()));
    }
    let len = match d.kind {
        Kind::PositiveList { len } => len,
        _ => 1,
    };
    let bound = |key: &str| -> Result<Vec<f64>, SpaceError> {
        let v = o.get(key).ok_or_else(|| bad(format!("needs \"{key}\"")))?;
        let xs: Vec<f64> = match v {
            Value::Array(a) if len > 1 || matches!(d.kind, Kind::PositiveList { .. }) => {
                if a.len() != len {
                    return Err(bad(format!(
                        "\"{key}\" has {} values, the option has {len} dimensions",
                        a.len()
                    )));
                }
                a.iter()
                    .map(|x| {
                        x.as_f64()
                            .ok_or_else(|| bad(format!("\"{key}\": not a number")))
                    })
                    .collect::<Result<_, _>>()?
            }
            x => vec![
                x.as_f64()
                    .ok_or_else(|| bad(format!("\"{key}\": not a number")))?;
                len
            ],
        };
        if let Some(x) = xs.iter().find(|x| !x.is_finite()) {
            return Err(bad(format!("\"{key}\" {x} is not finite")));
        }
        Ok(xs)
    };
    let (low, high) = (bound("low")?, bound("high")?);
    let default_scale = match &d.range {
        Range::Numeric { scale, .. } => *scale,
        Range::Choices(_) => Scale::Linear,
    };
    let scale = match o.get("scale") {
        None => default_scale,
        Some(s) => {
            let t = flag_text(s);
            Scale::parse(&t).ok_or_else(|| SpaceError::BadScale {
                name: name.clone(),
                scale: t.clone(),
                allowed: "log, linear, int or int-log",
            })?
        }
    };
    let integer = matches!(d.kind, Kind::Integer { .. });
    if integer != scale.integer() {
        return Err(SpaceError::BadScale {
            name,
            scale: scale.as_str().into(),
            allowed: if integer {
                "int or int-log (an integer option)"
            } else {
                "log or linear (a real option)"
            },
        });
    }
    for i in 0..len {
        let (l, h) = (low[i], high[i]);
        if l > h {
            return Err(bad(format!("low {l} is above high {h}")));
        }
        if matches!(scale, Scale::Log | Scale::IntLog) && l <= 0.0 {
            return Err(bad(format!(
                "scale {} needs low > 0, got {l}",
                scale.as_str()
            )));
        }
        let (min, max) = match d.kind {
            Kind::Positive | Kind::PositiveList { .. } => (f64::MIN_POSITIVE, f64::MAX),
            Kind::Bounded { min, max } => (min, max),
            Kind::Integer { min, max } => (min as f64, max as f64),
            Kind::Choice(_) => (f64::NEG_INFINITY, f64::INFINITY),
        };
        if l < min || h > max {
            return Err(bad(format!(
                "[{l}, {h}] leaves what the flag takes, [{min}, {max}]"
            )));
        }
        if integer && (l.fract() != 0.0 || h.fract() != 0.0) {
            return Err(bad(format!(
                "an integer option needs integral bounds, got [{l}, {h}]"
            )));
        }
    }
    let fill = match (o.get("fill"), &d.kind) {
        (None, Kind::PositiveList { .. }) => match &d.range {
            Range::Numeric { fill, .. } => *fill,
            Range::Choices(_) => Some(Fill::Shared),
        },
        (None, _) => None,
        (Some(f), Kind::PositiveList { .. }) => Some(match flag_text(f).as_str() {
            "shared" => Fill::Shared,
            "per-dimension" => Fill::PerDimension,
            t => return Err(bad(format!("fill {t:?}: expected shared or per-dimension"))),
        }),
        (Some(_), _) => return Err(bad("\"fill\" applies to a per-dimension option only".into())),
    };
    Ok(Dim {
        range: Range::Numeric {
            low,
            high,
            scale,
            fill,
        },
        structural: d.structural,
        ..d.clone()
    })
}

/// The ranges `[x / down, x * up]` around each value of `x` (a default vector).
pub fn around(x: &[f64], down: f64, up: f64) -> (Vec<f64>, Vec<f64>) {
    (
        x.iter().map(|v| v / down).collect(),
        x.iter().map(|v| v * up).collect(),
    )
}

/// The default space of the learner `spec.algo`, around the task's tuned options in `spec`
/// (each learner file's `space`): what `metaprim tune` searches without `--space`.
pub fn default_space(spec: &crate::LearnerSpec) -> Space {
    let dims = match spec.algo {
        Algo::Crkr => crate::crkr::space(&spec.crkr),
        Algo::Rwr => crate::rwr::space(&spec.rwr),
        Algo::Fd => crate::fd::space(&spec.fd),
        Algo::Creps => crate::creps::space(&spec.creps),
        Algo::Ccmaes => crate::ccmaes::space(&spec.ccmaes),
        Algo::GprPrior | Algo::GprFinal => crate::gpr::space(&spec.gpr),
    };
    Space {
        algo: spec.algo,
        dims,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crkr() -> Space {
        Space {
            algo: Algo::Crkr,
            dims: crate::crkr::space(&crate::crkr::CrkrOptions::default()),
        }
    }

    #[test]
    fn draws_stay_in_range_and_repeat() {
        let s = crkr().searched();
        for k in 0..200 {
            let d = s.draw(7, k);
            assert_eq!(d, s.draw(7, k));
            let lambda = d[0].1.as_f64().unwrap();
            assert!((0.05..=5.0).contains(&lambda), "{lambda}");
            let e = d[1].1.as_array().unwrap();
            // One shared multiplier: both dimensions equal for equal defaults.
            assert_eq!(e[0], e[1]);
        }
        assert_ne!(s.draw(7, 0), s.draw(7, 1));
        assert_ne!(s.draw(7, 0), s.draw(8, 0));
    }

    #[test]
    fn int_scales_cover_their_ends() {
        let mut seen = [false; 3];
        let mut rng = Rng::new(1);
        for _ in 0..300 {
            let v = Scale::Int.at(1.0, 3.0, rng.uniform_f64());
            seen[v as usize - 1] = true;
        }
        assert_eq!(seen, [true; 3]);
        assert_eq!(Scale::IntLog.at(2.0, 1000.0, 0.0), 2.0);
        assert_eq!(Scale::IntLog.at(2.0, 1000.0, 1.0), 1000.0);
        assert!((Scale::Log.at(0.1, 10.0, 0.5) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_space_file_is_checked() {
        let d = crkr();
        let ok = r#"{"algo":"crkr","options":{"lambda":{"low":0.1,"high":2},
            "capacity":{"low":50,"high":200,"scale":"int-log"},
            "eviction":{"choices":["oldest","local:8"]}}}"#;
        let s = Space::from_json(ok, &d).unwrap();
        assert_eq!(s.dims.len(), 3);
        assert_eq!(s.dims[0].name, "lambda");
        for (text, want) in [
            (
                r#"{"options":{"lamda":{"low":1,"high":2}}}"#,
                "no such tunable option",
            ),
            (r#"{"options":{"lambda":{"low":2,"high":1}}}"#, "above high"),
            (
                r#"{"options":{"lambda":{"low":0,"high":1}}}"#,
                "needs low > 0",
            ),
            (
                r#"{"options":{"lambda":{"low":1,"high":2,"scale":"int"}}}"#,
                "does not apply",
            ),
            (
                r#"{"options":{"lambda":{"low":1,"high":2,"scale":"cubic"}}}"#,
                "does not apply",
            ),
            (
                r#"{"options":{"capacity":{"low":1.5,"high":20,"scale":"int"}}}"#,
                "leaves what",
            ),
            (
                r#"{"options":{"capacity":{"low":10,"high":20,"scale":"log"}}}"#,
                "does not apply",
            ),
            (
                r#"{"options":{"eviction":{"choices":["newest"]}}}"#,
                "not one of",
            ),
            (
                r#"{"options":{"exploration-scale":{"low":[1,1,1],"high":3}}}"#,
                "3 values",
            ),
            (
                r#"{"options":{"lambda":{"low":1,"high":"x"}}}"#,
                "not a number",
            ),
            (r#"{"algo":"rwr","options":{}}"#, "--algo rwr"),
            (r#"{"options":{}}"#, "nothing"),
            (r#"[1]"#, "JSON object"),
            (r#"{"option":{}}"#, "unknown key"),
        ] {
            let e = Space::from_json(text, &d).unwrap_err().to_string();
            assert!(
                e.contains(want) || (want == "nothing" && e.contains("no option")),
                "{text}: {e}"
            );
        }
    }

    #[test]
    fn grid_and_flags() {
        let s = Space {
            algo: Algo::Creps,
            dims: vec![
                Dim::scalar("creps-epsilon", 0.1, 10.0, Scale::Log, Kind::Positive),
                Dim::choices("creps-features", &["linear", "quadratic"]),
            ],
        };
        let g = s.grid(3);
        assert_eq!(g.len(), 6);
        assert_eq!(s.grid_len(3), 6);
        assert_eq!(flag_text(&g[0][0].1), "0.1");
        assert_eq!(flag_text(&g[5][0].1), "10");
        assert_eq!(flag_text(&g[5][1].1), "quadratic");
        assert_eq!(flag_text(&json!([3.5, 2])), "3.5,2");
    }
}
