//! A board reset in the middle of a run loses nothing: the host's `RemoteCrkr` keeps a
//! checkpoint (a snapshot) and the reports made since; after the reset it restores and replays
//! them on the new board, and the run finishes with the learner an uninterrupted run ends with,
//! bit for bit (same snapshot bytes, same costs). Shown with loopback boards (the QEMU version,
//! killing the emulator, belongs to the firmware's tests).

use metaprim_core::Rng;
use metaprim_learners::crkr::{Acceptance, CrkrOptions};
use metaprim_learners::remote::{Boards, RemoteCrkr};
use metaprim_learners::Learner;
use metaprim_link::{Loopback, Via};
use metaprim_tasks::cannon::Cannon;
use metaprim_tasks::Task;
use std::time::Duration;

fn opts() -> CrkrOptions {
    CrkrOptions {
        capacity: 24,
        acceptance: Acceptance::All,
        ..CrkrOptions::default()
    }
}

fn learner(seed: u64) -> RemoteCrkr {
    let boards = Boards::new(Via::Loopback, 0.0, 24, seed, Duration::ZERO).unwrap();
    let task = Cannon::new();
    let init = task.demonstrations()[0].clone();
    RemoteCrkr::new(
        &boards,
        0,
        &opts(),
        core::slice::from_ref(&init),
        task.meta_limits(),
        task.state_bounds(),
        seed,
    )
    .unwrap()
}

/// `n` episodes of Algorithm 1 on the cannon; returns their costs.
fn episodes(l: &mut RemoteCrkr, states: &mut Rng, n: usize) -> Vec<f64> {
    let mut task = Cannon::new();
    (0..n)
        .map(|_| {
            let mut s = [0.0; 2];
            task.draw_state(states, &mut s);
            let mut g = [0.0; 2];
            l.sample(&s, &mut g).unwrap();
            let out = task.run(&s, &g).unwrap();
            l.observe(&s, &g, &out.feedback()).unwrap();
            out.cost
        })
        .collect()
}

fn fresh_board() -> Box<dyn metaprim_link::Transport> {
    Box::new(Loopback::board(128, 6, 15, 0).unwrap())
}

#[test]
fn a_board_reset_mid_run_loses_nothing() {
    let seed = 77;
    // Uninterrupted.
    let mut a = learner(seed);
    let mut sa = Rng::new(5);
    let costs_a = episodes(&mut a, &mut sa, 150);
    let snap_a = a.board_snapshot().unwrap();
    assert!(a.board_stats().unwrap().evictions > 0, "the buffer evicted");

    // Checkpoint at 60, board lost at 100, recovered on a new board, finished.
    let mut b = learner(seed);
    let mut sb = Rng::new(5);
    let mut costs_b = episodes(&mut b, &mut sb, 60);
    b.checkpoint().unwrap();
    costs_b.extend(episodes(&mut b, &mut sb, 40));
    b.recover(fresh_board(), &Via::Loopback).unwrap();
    costs_b.extend(episodes(&mut b, &mut sb, 50));
    assert_eq!(costs_a, costs_b);
    assert_eq!(
        snap_a,
        b.board_snapshot().unwrap(),
        "same learner, bit for bit"
    );

    // Without a checkpoint the whole journal is replayed.
    let mut c = learner(seed);
    let mut sc = Rng::new(5);
    let mut costs_c = episodes(&mut c, &mut sc, 90);
    c.recover(fresh_board(), &Via::Loopback).unwrap();
    costs_c.extend(episodes(&mut c, &mut sc, 60));
    assert_eq!(costs_a, costs_c);
    assert_eq!(snap_a, c.board_snapshot().unwrap());

    // A lost board that is not recovered differs (the test can fail).
    let mut d = learner(seed);
    let mut sd = Rng::new(5);
    episodes(&mut d, &mut sd, 100);
    let mut fresh = learner(seed);
    episodes(&mut fresh, &mut sd, 50);
    assert_ne!(snap_a, fresh.board_snapshot().unwrap());
}
