//! `metaprim crkr eval FILE.json`: CrKR predictions (paper sec. 2.3) for a training set and
//! queries given as JSON, computed by the core's incremental path (one `push` per sample) at f64.
//!
//! Input: `{"bandwidths":[..], "lambda":x, "variance":"text"|"box", "prior_mean":[..]
//! (optional), "samples":[{"state":[..],"meta":[..],"cost":c}, ...], "queries":[[..], ...]}`,
//! state dimension = number of bandwidths (1..=16), meta dimension from the samples or the prior
//! (1..=16). Output: `{"mean":[[..]..],"variance":[..]}` on stdout.
//!
//! Bounds, checked before anything is allocated (exit 2 with the limit): the file is at most
//! [`MAX_EVAL_FILE_BYTES`] and holds at most [`MAX_EVAL_SAMPLES`] samples. The buffer's packed
//! factor takes n²/2 scalars and the pushes cost O(n³) in all, so the sample cap is the CLI's
//! `MAX_CAPACITY` (4096 samples: ~70 MB, about a second); 100 000 samples would need 40 GB.

use clap::{Args, Subcommand};
use metaprim_core::crkr::{
    storage_len, Config, Crkr, Dims, VarianceMode, MAX_META_DIM, MAX_STATE_DIM,
};
use serde::Deserialize;
use std::path::PathBuf;

/// Largest `crkr eval` sample count: the CLI's capacity bound (see the module docs).
pub const MAX_EVAL_SAMPLES: usize = crate::cli::args::MAX_CAPACITY;

/// Largest `crkr eval` input file: 64 MiB, ample for [`MAX_EVAL_SAMPLES`] samples of the largest
/// dimensions and many queries, checked before the file is read.
pub const MAX_EVAL_FILE_BYTES: u64 = 64 << 20;

/// `metaprim crkr ...`.
#[derive(Args, Debug)]
pub struct CrkrArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: CrkrCommand,
}

/// CrKR subcommands.
#[derive(Subcommand, Debug)]
pub enum CrkrCommand {
    /// Predict mean and variance at the queries of a JSON file.
    Eval {
        /// The input JSON file.
        file: PathBuf,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EvalSample {
    state: Vec<f64>,
    meta: Vec<f64>,
    cost: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EvalInput {
    bandwidths: Vec<f64>,
    lambda: f64,
    variance: String,
    #[serde(default)]
    prior_mean: Option<Vec<f64>>,
    samples: Vec<EvalSample>,
    queries: Vec<Vec<f64>>,
}

/// Output of `crkr eval`.
#[derive(serde::Serialize, Debug, PartialEq)]
pub struct EvalOutput {
    /// Predicted mean per query (meta dimension each).
    pub mean: Vec<Vec<f64>>,
    /// Predicted variance per query.
    pub variance: Vec<f64>,
}

/// Runs `metaprim crkr ...`.
pub fn run(args: CrkrArgs) -> Result<(), String> {
    match args.command {
        CrkrCommand::Eval { file } => {
            let text = read_bounded(&file)?;
            let out =
                eval_json(&text).map_err(|e| format!("crkr eval: {}: {e}", file.display()))?;
            let s = serde_json::to_string(&out).map_err(|e| format!("crkr eval: {e}"))?;
            println!("{s}");
            Ok(())
        }
    }
}

/// Reads `file` as text, refusing one over [`MAX_EVAL_FILE_BYTES`] (checked on the metadata
/// and again while reading, for a file that grows or a device without a size).
fn read_bounded(file: &std::path::Path) -> Result<String, String> {
    use std::io::Read as _;
    let cannot = |e: std::io::Error| format!("crkr eval: cannot read {}: {e}", file.display());
    let too_big = || {
        format!(
            "crkr eval: {} is larger than the {MAX_EVAL_FILE_BYTES}-byte limit",
            file.display()
        )
    };
    let f = std::fs::File::open(file).map_err(cannot)?;
    if f.metadata().map_err(cannot)?.len() > MAX_EVAL_FILE_BYTES {
        return Err(too_big());
    }
    let mut text = String::new();
    f.take(MAX_EVAL_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(cannot)?;
    if text.len() as u64 > MAX_EVAL_FILE_BYTES {
        return Err(too_big());
    }
    Ok(text)
}

/// Evaluates the JSON text of a `crkr eval` input (see the module docs).
pub fn eval_json(text: &str) -> Result<EvalOutput, String> {
    let inp: EvalInput =
        serde_json::from_str(text).map_err(|e| format!("invalid input JSON: {e}"))?;
    let ds = inp.bandwidths.len();
    if ds == 0 || ds > MAX_STATE_DIM {
        return Err(format!(
            "\"bandwidths\" must have 1 to {MAX_STATE_DIM} entries, got {ds}"
        ));
    }
    let dg = match (inp.samples.first(), &inp.prior_mean) {
        (Some(s), _) => s.meta.len(),
        (None, Some(p)) => p.len(),
        (None, None) => {
            return Err("no samples and no \"prior_mean\": meta dimension unknown".into())
        }
    };
    if dg == 0 || dg > MAX_META_DIM {
        return Err(format!(
            "meta dimension must be 1 to {MAX_META_DIM}, got {dg}"
        ));
    }
    let mut cfg = Config::new(&inp.bandwidths, inp.lambda)
        .map_err(|_| "bandwidths and lambda must be finite and > 0".to_string())?;
    cfg.variance = match inp.variance.as_str() {
        "text" => VarianceMode::Text,
        "box" => VarianceMode::Box,
        other => {
            return Err(format!(
                "\"variance\" must be \"text\" or \"box\", got {other:?}"
            ))
        }
    };
    if let Some(p) = &inp.prior_mean {
        if p.len() != dg {
            return Err(format!(
                "\"prior_mean\" has {} entries, meta dimension is {dg}",
                p.len()
            ));
        }
        cfg = cfg
            .with_prior(p)
            .map_err(|e| format!("\"prior_mean\": {e}"))?;
    }
    if inp.samples.len() > MAX_EVAL_SAMPLES {
        return Err(format!(
            "{} samples: at most {MAX_EVAL_SAMPLES} (the buffer's factor grows as n²/2 and the \
             pushes as n³)",
            inp.samples.len()
        ));
    }
    let cap = inp.samples.len().max(1);
    let dims = Dims {
        capacity: cap,
        state_dim: ds,
        meta_dim: dg,
    };
    let mut c = Crkr::new(vec![0.0; storage_len(dims)], dims, cfg)
        .map_err(|(e, _)| format!("configuration: {e}"))?;
    for (i, s) in inp.samples.iter().enumerate() {
        if s.state.len() != ds || s.meta.len() != dg {
            return Err(format!(
                "sample {i}: state has {} entries (expected {ds}), meta {} (expected {dg})",
                s.state.len(),
                s.meta.len()
            ));
        }
        c.push(&s.state, &s.meta, s.cost)
            .map_err(|e| format!("sample {i}: {e}"))?;
    }
    let mut out = EvalOutput {
        mean: Vec::with_capacity(inp.queries.len()),
        variance: Vec::with_capacity(inp.queries.len()),
    };
    for (q, s) in inp.queries.iter().enumerate() {
        if s.len() != ds {
            return Err(format!("query {q}: {} entries, expected {ds}", s.len()));
        }
        let mut m = vec![0.0; dg];
        let v = c
            .predict(s, &mut m)
            .map_err(|e| format!("query {q}: {e}"))?;
        out.mean.push(m);
        out.variance.push(v);
    }
    Ok(out)
}
