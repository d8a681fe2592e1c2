//! Issue 13's settings on the command line: `--algo creps` (cannon and darts), where CrKR's
//! widths come from (`--bandwidths-from samples|optimum`), the paper's buffer (`--buffer paper`)
//! and the cannon's squared impact error (`impact.csv`, `plot --sq-impact-error`).

mod common;

use common::{assert_bad_input, metaprim, tmp};
use std::path::Path;

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn ok(args: &[&str]) -> String {
    let o = metaprim(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn bad_settings_exit_2_naming_the_option() {
    for (args, name) in [
        (
            vec![
                "cannon",
                "--bandwidths",
                "0.3,0.3",
                "--bandwidths-from",
                "samples",
            ],
            "--bandwidths",
        ),
        (
            vec!["cannon", "--algo", "rwr", "--bandwidths-from", "samples"],
            "--bandwidths-from",
        ),
        (
            vec![
                "cannon",
                "--algo",
                "gpr-prior",
                "--bandwidths-from",
                "samples",
            ],
            "--bandwidths-from",
        ),
        (
            vec!["darts", "--bandwidths-from", "optimum"],
            "--bandwidths-from optimum",
        ),
        (
            // The board runs the schedule (protocol 4), but only up to its schedule capacity.
            vec![
                "cannon",
                "--via",
                "loopback",
                "--bandwidths-from",
                "samples",
                "--capacity",
                "120",
            ],
            "--bandwidths-from samples",
        ),
        (
            vec![
                "cannon",
                "--bandwidths-from",
                "optimum",
                "--bandwidth-pilot",
                "50",
            ],
            "--bandwidth-pilot",
        ),
        (
            vec!["cannon", "--bandwidth-pilot", "0"],
            "--bandwidth-pilot",
        ),
        (
            vec!["cannon", "--bandwidth-pilot", "5000"],
            "--bandwidth-pilot",
        ),
        (
            vec!["cannon", "--buffer", "paper", "--shots", "20000"],
            "--buffer paper",
        ),
        (
            vec!["cannon", "--buffer", "paper", "--capacity", "50"],
            "--capacity",
        ),
        (
            vec!["cannon", "--algo", "rwr", "--buffer", "paper"],
            "--buffer",
        ),
        (
            vec!["cannon", "--algo", "crkr", "--creps-epsilon", "1"],
            "--creps-epsilon",
        ),
        (
            vec!["cannon", "--algo", "creps", "--lambda", "0.3"],
            "--lambda",
        ),
        (
            vec!["cannon", "--algo", "creps", "--capacity", "50"],
            "--capacity",
        ),
        (
            vec!["cannon", "--algo", "creps", "--creps-epsilon", "0"],
            "--creps-epsilon",
        ),
        (
            vec!["cannon", "--algo", "creps", "--creps-window", "1"],
            "--creps-window",
        ),
        (
            vec!["cannon", "--algo", "creps", "--creps-update-every", "0"],
            "--creps-update-every",
        ),
        (
            vec!["cannon", "--algo", "creps", "--via", "loopback"],
            "--via",
        ),
        (
            vec!["darts", "--algo", "creps", "--max-age", "10"],
            "--max-age",
        ),
    ] {
        assert_bad_input(&[args], name);
    }
}

/// The default (widths from the run's own pilot) and the oracle write their choice into
/// `summary.json`, give different files, and both learn; `--bandwidths` fixes them.
#[test]
fn bandwidths_from_samples_and_optimum() {
    let (s, o, f) = (tmp("bw-samples"), tmp("bw-optimum"), tmp("bw-fixed"));
    let base = [
        "cannon", "--runs", "2", "--shots", "1500", "--seed", "3", "--out",
    ];
    ok(&[&base[..], &[s.to_str().unwrap()]].concat());
    ok(&[
        &base[..],
        &[o.to_str().unwrap(), "--bandwidths-from", "optimum"],
    ]
    .concat());
    ok(&[&base[..], &[f.to_str().unwrap(), "--bandwidths", "0.3,0.3"]].concat());
    let (js, jo, jf) = (summary(&s), summary(&o), summary(&f));
    let l = |j: &serde_json::Value| j["parameters"]["learner"].clone();
    assert_eq!(l(&js)["bandwidths_from"], "samples");
    assert_eq!(l(&js)["crkr"]["bandwidth_pilot"], 200);
    assert!(js["parameters"]["cross_validated"].is_null());
    assert_eq!(l(&jo)["bandwidths_from"], "optimum");
    assert!(jo["parameters"]["cross_validated"]["bandwidths"].is_array());
    assert!(l(&jf).get("bandwidths_from").is_none());
    assert_ne!(
        std::fs::read(s.join("curve.csv")).unwrap(),
        std::fs::read(f.join("curve.csv")).unwrap(),
        "the pilot's widths changed nothing"
    );
    for j in [&js, &jo] {
        for r in j["runs"].as_array().unwrap() {
            let (a, b) = (
                r["initial_test_cost"].as_f64().unwrap(),
                r["final_test_cost"].as_f64().unwrap(),
            );
            assert!(b < 0.5 * a, "{a} -> {b}");
        }
    }
}

/// C-REPS learns on the cannon (and writes the squared impact error beside the curve, which
/// the squared-error panel plots), and runs on the darts.
#[test]
fn creps_runs_on_the_cannon_and_the_darts() {
    let c = tmp("creps-cannon");
    ok(&[
        "cannon",
        "--algo",
        "creps",
        "--runs",
        "4",
        "--shots",
        "3000",
        "--seed",
        "2",
        "--out",
        c.to_str().unwrap(),
    ]);
    let j = summary(&c);
    assert_eq!(j["parameters"]["learner"]["creps"]["epsilon"], 2.0);
    assert_eq!(j["parameters"]["learner"]["creps"]["window"], 100);
    // C-REPS is erratic from run to run (measured, seed 2: final / initial test cost 0.81, 0.65,
    // 0.36, 0.45; seed 1: 0.51, 0.56, 1.30, 0.69): the median run must have learnt.
    let mut ratios: Vec<f64> = j["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["final_test_cost"].as_f64().unwrap() / r["initial_test_cost"].as_f64().unwrap())
        .collect();
    ratios.sort_by(f64::total_cmp);
    assert!(
        ratios[1] < 0.7,
        "final / initial test cost per run: {ratios:?}"
    );
    let csv = std::fs::read_to_string(c.join("curve.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().starts_with("creps,0,0,"));
    let imp = std::fs::read_to_string(c.join("impact.csv")).unwrap();
    assert!(imp.starts_with("algo,run,shots,sq_impact_error\n"));
    assert_eq!(imp.lines().count(), csv.lines().count());
    let last = |t: &str| -> f64 {
        t.lines()
            .rfind(|l| l.starts_with("creps,0,"))
            .unwrap()
            .rsplit(',')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    // The squared position error is part of the cost: never larger than it.
    assert!(last(&imp) <= last(&csv));
    let png = c.join("sq.png");
    let out = ok(&[
        "plot",
        "--sq-impact-error",
        c.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(out.contains("creps: median squared impact error"), "{out}");
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");

    let d = tmp("creps-darts");
    ok(&[
        "darts",
        "--algo",
        "creps",
        "--runs",
        "1",
        "--rollouts",
        "50",
        "--eval-every",
        "25",
        "--out",
        d.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(d.join("curve.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().starts_with("creps,0,0,"));
}

/// `--buffer paper` keeps every accepted sample: its capacity is the episodes plus the
/// demonstration, and its curve is labelled apart.
#[test]
fn the_papers_buffer_keeps_every_sample() {
    let d = tmp("paper-buffer");
    ok(&[
        "cannon",
        "--buffer",
        "paper",
        "--runs",
        "1",
        "--shots",
        "400",
        "--out",
        d.to_str().unwrap(),
    ]);
    let j = summary(&d);
    assert_eq!(j["parameters"]["learner"]["crkr"]["capacity"], 401);
    assert_eq!(j["algo"], "crkr-paper-buffer");
    assert!(j["parameters"]["learner"]["crkr"]["max_age"].is_null());
}

/// C-CMA-ES (`--algo ccmaes`, issue 27's second modern baseline) through the registry: on the
/// cannon with affine features both runs end within 5 % of the optimum after 1 500 shots
/// (measured, seed 1: +0.85 % median; 5 % from shot 1 259); its settings are recorded with their
/// sources; it runs on the darts; its flags are checked and refused for another learner.
#[test]
fn ccmaes_learns_the_cannon_and_runs_on_the_darts() {
    let c = tmp("ccmaes-cannon");
    ok(&[
        "cannon",
        "--algo",
        "ccmaes",
        "--ccmaes-features",
        "affine",
        "--runs",
        "2",
        "--shots",
        "1500",
        "--seed",
        "1",
        "--out",
        c.to_str().unwrap(),
    ]);
    let j = summary(&c);
    for r in j["runs"].as_array().unwrap() {
        let ex = r["final_excess_over_optimum"].as_f64().unwrap();
        assert!(ex < 0.05, "final excess {ex}: {r}");
    }
    assert_eq!(j["settings"]["ccmaes-features"]["value"], "affine");
    assert_eq!(j["settings"]["ccmaes-features"]["source"], "flag");
    assert_eq!(j["settings"]["ccmaes-sigma"]["source"], "default");
    let d = tmp("ccmaes-darts");
    ok(&[
        "darts",
        "--algo",
        "ccmaes",
        "--runs",
        "1",
        "--rollouts",
        "60",
        "--eval-every",
        "30",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(summary(&d)["algo"], "ccmaes");
    assert_bad_input(
        &[vec![
            "cannon",
            "--algo",
            "ccmaes",
            "--ccmaes-population",
            "3",
        ]],
        "--ccmaes-population must be between 4 and 100000, got 3",
    );
    assert_bad_input(
        &[vec!["cannon", "--ccmaes-sigma", "1"]],
        "--ccmaes-sigma does not apply to --algo crkr",
    );
}
