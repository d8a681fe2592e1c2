//! `metaprim demo`: README's main job. A short CrKR learning run on the toy cannon (paper sec.
//! 3.1), in memory, no hardware and no set-up: prints the falling test cost of the mean policy
//! against the physical optimum.

use clap::Args;
use metaprim_learners::LearnError;
use metaprim_study::{self as study, StudySpec};
use metaprim_tasks::cannon::{Cannon, TEST_STATES};

/// Most `--shots` of the demo (the cannon study's own bound is 10^8; the demo is a short run).
pub const MAX_DEMO_SHOTS: u64 = 1_000_000;

/// Options of `metaprim demo`.
#[derive(Args, Debug, Clone)]
pub struct DemoArgs {
    /// Shots of the learning run, 1 to 1 000 000.
    #[arg(long, default_value_t = 8000)]
    pub shots: u64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Runs `metaprim demo`.
pub fn run(a: &DemoArgs) -> Result<(), String> {
    if !(1..=MAX_DEMO_SHOTS).contains(&a.shots) {
        return Err(format!(
            "--shots must be between 1 and {MAX_DEMO_SHOTS}, got {}",
            a.shots
        ));
    }
    let spec = StudySpec {
        runs: 1,
        episodes: a.shots,
        seed: a.seed,
        learner: super::cannon::learner_defaults(),
        label: None,
        settings: Default::default(),
    };
    let seed = a.seed;
    let make_task =
        move |_: u64| -> Result<Cannon, LearnError> { Ok(Cannon::for_study(seed, TEST_STATES)) };
    println!(
        "metaprim demo: CrKR learns to shoot a toy cannon (Kober et al. 2012, sec. 3.1).\n\
         State: desired distance in [1, 3] m and wind in [0, 1] m/s; meta-parameters: the ball's\n\
         initial velocity; cost: squared miss + 0.01 x squared impact speed. Start: the paper's\n\
         high parabola (1, 10) m/s. Test cost: mean cost of the mean policy on 25 unseen states.\n"
    );
    let t0 = std::time::Instant::now();
    let make_learner = study::in_process(seed, &make_task);
    let st =
        study::run_study(&spec, &make_task, &make_learner, &|_| {}).map_err(|e| e.to_string())?;
    let secs = t0.elapsed().as_secs_f64();
    let optimum = make_task(0).map_err(|e| e.to_string())?.test_optimum();
    let opt = optimum.iter().map(|o| o.1).sum::<f64>() / optimum.len() as f64;
    println!(
        "{:>8}  {:>10}  {:>12}",
        "shots", "test cost", "over optimum"
    );
    let mut next = 0u64;
    for (_, p) in &st.runs[0].evals {
        if p.shots >= next || p.shots == a.shots {
            println!(
                "{:>8}  {:>10.5}  {:>11.1}%",
                p.shots,
                p.test_cost,
                100.0 * (p.test_cost / opt - 1.0)
            );
            next = if p.shots == 0 { 10 } else { p.shots * 2 };
        }
    }
    println!("\nphysical optimum (per-state numerical optimum, mean over the test set): {opt:.5}");
    println!(
        "{} shots in {secs:.2} s. The full benchmark: metaprim cannon --help",
        a.shots
    );
    Ok(())
}
