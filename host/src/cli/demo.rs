//! `metaprim demo`: README's main job. A short CrKR learning run on the toy cannon (paper sec.
//! 3.1), in memory, no hardware and no set-up: prints the falling test cost of the mean policy
//! against the physical optimum.

use crate::learn::experiment::{run_study, Algo, Spec};
use clap::Args;

/// Options of `metaprim demo`.
#[derive(Args, Debug, Clone)]
pub struct DemoArgs {
    /// Shots of the learning run.
    #[arg(long, default_value_t = 8000)]
    pub shots: u64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Runs `metaprim demo`.
pub fn run(a: &DemoArgs) -> Result<(), String> {
    if a.shots == 0 {
        return Err("--shots must be at least 1".into());
    }
    let spec = Spec::new(Algo::Crkr, 1, a.shots, a.seed);
    println!(
        "metaprim demo: CrKR learns to shoot a toy cannon (Kober et al. 2012, sec. 3.1).\n\
         State: desired distance in [1, 3] m and wind in [0, 1] m/s; meta-parameters: the ball's\n\
         initial velocity; cost: squared miss + 0.01 x squared impact speed. Start: the paper's\n\
         high parabola (1, 10) m/s. Test cost: mean cost of the mean policy on 25 unseen states.\n"
    );
    let t0 = std::time::Instant::now();
    let st = run_study(&spec, &|_| {}).map_err(|e| e.to_string())?;
    let secs = t0.elapsed().as_secs_f64();
    let opt = st.optimum.mean;
    println!(
        "{:>8}  {:>10}  {:>12}",
        "shots", "test cost", "over optimum"
    );
    let curve = &st.curves[0];
    let mut next = 0u64;
    for p in curve {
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
