//! Learners of `metaprim-learners` on tasks of `metaprim-tasks`: the study crate is where the
//! two meet, so tests that need both live here.

use metaprim_core::Rng;
use metaprim_learners::creps::{Creps, CrepsConfig};
use metaprim_learners::Learner;
use metaprim_study::mean_policy_cost;
use metaprim_tasks::cannon::Cannon;
use metaprim_tasks::Task;

/// A reduced cannon study: 3000 shots of C-REPS bring the mean policy's test cost well below
/// the initial example's (about 1.08; measured 0.53), and the updates keep the bound.
#[test]
fn creps_learns_on_the_cannon() {
    let mut task = Cannon::for_study(1, 25);
    let init = task.demonstrations()[0].meta.clone();
    let bounds = task.state_bounds().to_vec();
    let mut l = Creps::new(CrepsConfig::default(), &bounds, &init, 7).unwrap();
    let states = task.test_states().to_vec();
    let before = mean_policy_cost(&mut task, &mut l, &states).unwrap();
    let mut rng = Rng::new(11);
    let (mut s, mut g) = ([0.0; 2], [0.0; 2]);
    for _ in 0..3000 {
        task.draw_state(&mut rng, &mut s);
        l.sample(&s, &mut g).unwrap();
        let o = task.run(&s, &g).unwrap();
        l.observe(&s, &g, &o.feedback()).unwrap();
    }
    let after = mean_policy_cost(&mut task, &mut l, &states).unwrap();
    assert!(after < 0.7 * before, "{before} -> {after}");
    assert!(l.last_kl().unwrap() <= 2.0 + 1e-3);
}
