//! A whole learning run (Algorithm 1) with the policy behind the link: over a clean loopback,
//! over a loopback that drops, duplicates, truncates and bit-flips frames in both directions,
//! and in-process with the core's f32 learner. All three must end in the same learner, bit for
//! bit: no sample lost or counted twice, no extra random draws.

#[path = "protocol_common.rs"]
mod common;

use common::*;
use metaprim_core::crkr::{self, Crkr};
use metaprim_core::Rng;
use metaprim_link::{Client, ClientConfig, Faulty, Loopback};
use std::time::Duration;

use metaprim_core::protocol::RequestBody;

const EPISODES: usize = 250;
const CAPACITY: u16 = 32;

/// The same loop with the core's learner in-process (f32), no link.
fn learn_in_process(seed: u64) -> (Vec<f32>, Vec<f32>, u64) {
    let cfg = crkr::Config::new(&[0.4f32, 0.3], 0.5)
        .and_then(|c| c.with_prior(&[1.0, 10.0]))
        .unwrap()
        .with_eviction(crkr::Eviction::LocalWorst { k: 4 });
    let dims = crkr::Dims {
        capacity: CAPACITY as usize,
        state_dim: 2,
        meta_dim: 2,
    };
    let storage = vec![0.0f32; crkr::storage_len(dims)];
    let mut l = Crkr::new(storage, dims, cfg).unwrap();
    let mut rng = Rng::new(seed);
    let mut costs = Vec::new();
    for _ in 0..EPISODES {
        let s = [rng.uniform(1.0f32, 3.0), rng.uniform(0.0f32, 1.0)];
        let mut g = [0.0f32; 2];
        l.sample(&s, &mut rng, &mut g).unwrap();
        let cost = toy_cost(&s, &g);
        costs.push(cost);
        l.observe(Some((&s, &g, cost))).unwrap();
    }
    (l.raw_storage().to_vec(), costs, l.evictions())
}

/// The learner's words inside a host snapshot (see `firmware/src/handler/snapshot.rs` for the format).
fn words(snapshot: &[u8]) -> Vec<u32> {
    let hl = u16::from_le_bytes([snapshot[0], snapshot[1]]) as usize;
    snapshot[2 + hl..snapshot.len() - 4]
        .chunks_exact(4)
        .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        .collect()
}

#[test]
fn faulty_link_learns_exactly_like_a_clean_one_and_in_process() {
    let seed = 2024;
    let (clean, clean_link) = learn(board(1), seed, EPISODES, CAPACITY, Duration::ZERO);
    assert_eq!(clean_link.resends, 0);
    assert_eq!(clean.stats.reports as usize, EPISODES);
    assert_eq!(clean.stats.samples as usize, EPISODES);
    assert!(clean.stats.evictions > 0, "the buffer filled and evicted");
    // Learning happened: the last fifth of the episodes cost less than the first fifth.
    let fifth = EPISODES / 5;
    let early: f32 = clean.costs[..fifth].iter().sum();
    let late: f32 = clean.costs[EPISODES - fifth..].iter().sum();
    assert!(late < 0.7 * early, "late {late} vs early {early}");

    // In-process f32 learner: the same words, the same costs.
    let (raw, costs, evictions) = learn_in_process(seed);
    assert_eq!(
        words(&clean.snapshot),
        raw.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(clean.costs, costs);
    assert_eq!(clean.stats.evictions, evictions);

    for (rate, fseed) in [(0.05, 1u64), (0.25, 2)] {
        let link = Faulty::new(board(1), rate, fseed);
        let (faulty, link_stats) = learn(link, seed, EPISODES, CAPACITY, Duration::ZERO);
        assert!(
            link_stats.resends > 0,
            "faults at rate {rate} forced resends"
        );
        assert_eq!(
            faulty.stats.reports as usize, EPISODES,
            "no report lost or applied twice"
        );
        assert_eq!(
            faulty.stats.samples as usize, EPISODES,
            "no sample drawn twice"
        );
        assert!(
            faulty.stats.errors.duplicates
                + faulty.stats.errors.crc
                + faulty.stats.errors.undecodable
                > 0
        );
        assert_eq!(faulty.costs, clean.costs);
        assert_eq!(
            faulty.snapshot, clean.snapshot,
            "final learner identical at fault rate {rate}"
        );
    }
}

#[test]
fn fault_injector_hits_every_kind() {
    let mut link = Faulty::new(Loopback::board(8, 2, 2, 0).unwrap(), 0.5, 9);
    let mut c = Client::new(
        &mut link,
        ClientConfig {
            timeout: std::time::Duration::ZERO,
            retries: 500,
            ..ClientConfig::default()
        },
    );
    for _ in 0..400 {
        c.call(RequestBody::Stats).unwrap();
    }
    let (tx, rx) = link.counts();
    for k in [tx, rx] {
        assert!(
            k.dropped > 0 && k.duplicated > 0 && k.truncated > 0 && k.flipped > 0,
            "{k:?}"
        );
        let hit = k.faults() as f64 / k.frames as f64;
        assert!((0.35..0.65).contains(&hit), "hit fraction {hit}");
    }
}

/// A board with a forgetting window equals the in-process `CrkrLearner<f32>` with the same
/// window, sample for sample, through the loopback: the shots the acceptance rule does not take
/// reach the board as `Tick`s, so both clocks count every observation and both forget the same
/// samples (the same core code runs on both sides).
#[test]
fn a_board_with_a_forgetting_window_equals_the_in_process_learner() {
    use metaprim_learners::crkr::{CrkrLearner, CrkrOptions};
    use metaprim_learners::remote::{Boards, RemoteCrkr};
    use metaprim_learners::Learner;
    use metaprim_link::Via;
    use metaprim_tasks::cannon::Cannon;
    use metaprim_tasks::Task;

    let (seed, max_age) = (31, 15u64);
    let opts = CrkrOptions {
        capacity: 24,
        max_age: Some(max_age),
        ..CrkrOptions::default()
    };
    let mut task = Cannon::new();
    let init = task.demonstrations()[0].clone();
    let boards = Boards::new(Via::Loopback, 0.0, 24, seed, Duration::ZERO).unwrap();
    let mut board = RemoteCrkr::new(
        &boards,
        0,
        &opts,
        core::slice::from_ref(&init),
        task.meta_limits(),
        task.state_bounds(),
        seed,
    )
    .unwrap();
    let mut local = CrkrLearner::<f32>::new(&opts, core::slice::from_ref(&init), seed).unwrap();
    let mut states = Rng::new(8);
    let mut missed = 0;
    for episode in 0..300 {
        let mut s = [0.0; 2];
        task.draw_state(&mut states, &mut s);
        let (mut gb, mut gl) = ([0.0; 2], [0.0; 2]);
        board.sample(&s, &mut gb).unwrap();
        local.sample(&s, &mut gl).unwrap();
        assert_eq!(gb, gl, "episode {episode}");
        let out = task.run(&s, &gb).unwrap().feedback();
        missed += usize::from(!out.accepted);
        board.observe(&s, &gb, &out).unwrap();
        local.observe(&s, &gl, &out).unwrap();
    }
    assert!(missed > 0, "some shots were not offered (Ticks were sent)");
    let c = local.inner();
    assert_eq!(
        u64::from(c.clock()),
        1 + 300,
        "the initial example and every shot"
    );
    assert!(
        c.len() as u64 <= max_age + 1,
        "the window acted: {} held",
        c.len()
    );
    // The board's learner holds the same words: samples, factor, stamps and clock.
    assert_eq!(
        words(&board.board_snapshot().unwrap()),
        c.raw_storage()
            .iter()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    );
}
