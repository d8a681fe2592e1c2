//! Runs the `metaprim` binary: `crkr eval` on reference-vector cases (converted to the CLI's
//! input format) must match within the file's tolerance, and bad files must give a clear error
//! and exit code 2.

mod common;

use common::{assert_bad_input, metaprim};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::Command;

fn vectors() -> Value {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/data/crkr_vectors.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn write_tmp(name: &str, text: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn eval(path: &PathBuf) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_metaprim"))
        .args(["crkr", "eval"])
        .arg(path)
        .output()
        .unwrap()
}

fn case_input(case: &Value, variance: &str) -> Value {
    let s = case["S"].as_array().unwrap();
    let g = case["Gamma"].as_array().unwrap();
    let c = case["costs"].as_array().unwrap();
    let samples: Vec<Value> = (0..s.len())
        .map(|i| json!({"state": s[i], "meta": g[i], "cost": c[i]}))
        .collect();
    json!({
        "bandwidths": case["bandwidths"],
        "lambda": case["lam"],
        "variance": variance,
        "samples": samples,
        "queries": case["queries"],
    })
}

#[test]
fn eval_reproduces_vector_cases() {
    let v = vectors();
    let cases = v["cases"].as_array().unwrap();
    for (ci, case) in cases
        .iter()
        .enumerate()
        .filter(|(i, _)| [0, 2, 3].contains(i))
    {
        for (mode, key) in [("text", "variance_text"), ("box", "variance_box")] {
            let p = write_tmp(
                &format!("case{ci}_{mode}.json"),
                &case_input(case, mode).to_string(),
            );
            let out = eval(&p);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let got: Value = serde_json::from_slice(&out.stdout).unwrap();
            let ev = case[key].as_array().unwrap();
            let em = case["mean"].as_array().unwrap();
            let gv = got["variance"].as_array().unwrap();
            let gm = got["mean"].as_array().unwrap();
            assert_eq!(gv.len(), ev.len());
            for q in 0..ev.len() {
                assert!((gv[q].as_f64().unwrap() - ev[q].as_f64().unwrap()).abs() <= 1e-9);
                for d in 0..2 {
                    let e = em[q][d].as_f64().unwrap();
                    assert!((gm[q][d].as_f64().unwrap() - e).abs() <= 1e-9 * (1.0 + e.abs()));
                }
            }
        }
    }
}

#[test]
fn eval_with_prior_and_no_samples_returns_the_prior() {
    let p = write_tmp(
        "prior.json",
        r#"{"bandwidths":[1.0],"lambda":0.5,"variance":"text","prior_mean":[2.0,-1.0],"samples":[],"queries":[[0.0]]}"#,
    );
    let out = eval(&p);
    assert!(out.status.success());
    let got: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(got, json!({"mean": [[2.0, -1.0]], "variance": [1.5]}));
}

#[test]
fn bad_files_exit_2_with_a_message() {
    let ok_sample = r#"{"state":[0.0],"meta":[1.0],"cost":0.5}"#;
    let bad: [(&str, String, &str); 8] = [
        ("malformed", "{not json".into(), "invalid input JSON"),
        (
            "negcost",
            r#"{"bandwidths":[1.0],"lambda":0.5,"variance":"text","samples":[{"state":[0.0],"meta":[1.0],"cost":-1}],"queries":[]}"#.to_string(),
            "cost must be > 0",
        ),
        (
            "dims",
            format!(
                r#"{{"bandwidths":[1.0],"lambda":0.5,"variance":"text","samples":[{ok_sample},{{"state":[0.0,1.0],"meta":[1.0],"cost":1}}],"queries":[]}}"#
            ),
            "sample 1",
        ),
        (
            "query",
            format!(
                r#"{{"bandwidths":[1.0],"lambda":0.5,"variance":"text","samples":[{ok_sample}],"queries":[[1.0,2.0]]}}"#
            ),
            "query 0",
        ),
        (
            "mode",
            format!(
                r#"{{"bandwidths":[1.0],"lambda":0.5,"variance":"wide","samples":[{ok_sample}],"queries":[]}}"#
            ),
            "\"text\" or \"box\"",
        ),
        (
            "lambda",
            format!(
                r#"{{"bandwidths":[1.0],"lambda":0,"variance":"text","samples":[{ok_sample}],"queries":[]}}"#
            ),
            "lambda",
        ),
        (
            "toobig",
            format!(
                r#"{{"bandwidths":[{}],"lambda":0.5,"variance":"text","samples":[],"queries":[]}}"#,
                ["1.0"; 17].join(",")
            ),
            "bandwidths",
        ),
        (
            "unknown",
            format!(
                r#"{{"bandwidths":[1.0],"lambda":0.5,"variance":"text","samples":[{ok_sample}],"queries":[],"extra":1}}"#
            ),
            "unknown field",
        ),
    ];
    for (name, text, msg) in bad {
        let p = write_tmp(&format!("bad_{name}.json"), &text);
        let out = eval(&p);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(msg), "{name}: {err}");
    }
    let out = eval(&PathBuf::from("/nonexistent/crkr.json"));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
}

#[test]
fn bench_crkr_prints_the_documented_json() {
    let out = metaprim(&[
        "bench",
        "crkr",
        "--capacity",
        "16",
        "--state-dim",
        "2",
        "--meta-dim",
        "2",
        "--episodes",
        "5",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["capacity"], 16);
    let (x, y, r) = (
        v["incremental_ns_per_episode"].as_f64().unwrap(),
        v["refactor_ns_per_episode"].as_f64().unwrap(),
        v["ratio"].as_f64().unwrap(),
    );
    assert!(x > 0.0 && y > 0.0 && (r - y / x).abs() <= 1e-9 * r);
}

#[test]
fn bench_and_qemu_bad_input_exit_2_with_a_message() {
    let cases = [
        vec!["bench", "dmp", "--bases", "7"],
        vec!["bench", "dmp", "--dof", "0"],
        vec!["bench", "dmp", "--steps", "0"],
        vec!["bench", "dmp", "--integrator", "leapfrog"],
        vec!["bench", "crkr", "--capacity", "0"],
        vec!["qemu", "--image", "/nonexistent/metaprim-firmware.elf"],
    ];
    assert_bad_input(&cases, "");
}

#[test]
fn bench_dmp_prints_the_documented_json() {
    let out = metaprim(&[
        "bench",
        "dmp",
        "--dof",
        "7",
        "--bases",
        "25",
        "--integrator",
        "euler",
        "--steps",
        "2000",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["dof"].as_u64(), v["bases"].as_u64()),
        (Some(7), Some(25))
    );
    assert_eq!(v["integrator"], "euler");
    assert!(v["ns_per_step"].as_f64().unwrap() > 0.0);
}
