//! The score MDP of the ball-throwing game (paper sec. 3.4.1, 3.4.2) and exact policy iteration
//! on it.
//!
//! # The game as an MDP
//! - States: the scores 0..=10 ([`MAX_SCORE`]), plus the absorbing states *bust* and *stand*.
//! - Behaviours ([`Behaviour`]): aim at target 1, 2 or 3 (worth [`TARGET_POINTS`] = 1, 2, 3),
//!   and stand.
//! - Aiming at a target from score s: with the probabilities of a [`TransitionMatrix`] row, target
//!   o is hit (score s + points(o), or bust if that exceeds 10) or the throw misses (score stays
//!   s). Standing ends the game with reward s; busting ends it with reward −10
//!   ([`BUST_REWARD`]); every other transition has reward 0.
//! - The horizon: the paper's episodic game "with a finite horizon, which can be expressed
//!   equivalently as an infinite horizon problem where we define an absorbing terminal state in
//!   which all actions receive an immediate reward of 0". So bust and stand are that absorbing
//!   terminal state (value 0 after the terminal reward), the game ends when the player stands or
//!   busts, and the number of throws is not limited or punished ("as the number of throws is not
//!   punished", Fig. 20). A discount γ ∈ (0, 1] is available; the paper's game is γ = 1.
//!
//! # Policy iteration
//! Policy evaluation is exact: a score never decreases, so the linear system V = R_π + γ P_π V is
//! triangular apart from the miss self-loops, and is solved from score 10 down, with
//! V(s) = Q̃(s, π(s)) where
//!
//! Q̃(s, b) = [Σ_o P_bo (γ V(s + points(o)) or −10 if s + points(o) > 10)] / (1 − γ P_b,miss)
//!
//! is the value of choosing b at s *every time* s is visited (the geometric sum over the misses
//! that keep the score). If γ P_b,miss = 1 the throw never leaves s and Q̃ = 0 (no reward ever).
//! Improvement is greedy in Q̃. Q̃ and the one-step Q(s, b) = r + γ Σ P V agree at the optimum
//! (V is the fixed point of the ordinary Bellman optimality equation; the tests check it to
//! 1e-9), but Q̃ never prefers an action that only loops. Because evaluation runs from the top
//! score down, the policy at score s is final once the scores above it are, so policy iteration
//! stops after at most 12 improvements.
//!
//! # Ties
//! **Ties are broken towards the higher behaviour** in the order aim-1 < aim-2 < aim-3 < stand:
//! of two aims with equal value the one at the more valuable target (fewer throws to the same
//! score: with perfect accuracy 3 + 3 + 3 + 1 = 10 in 4 throws), and of throwing and standing
//! with equal value, standing (the safe choice; it also ends a game in which no target can be
//! hit). Two values tie if they differ by at most 16 ε · 10 (ε = machine epsilon of `T`). So the
//! result is the same whatever the initial policy, and a computed policy always ends the game
//! with probability 1 unless hits have probability 0 from a score at which standing is worse,
//! which cannot happen (standing at s ≥ 0 is worth s ≥ 0 = the value of looping).

use super::transition::TransitionMatrix;
use super::StrategyError;
use crate::Real;

/// The highest score that does not bust.
pub const MAX_SCORE: u8 = 10;
/// Number of score states, 0..=10.
pub const SCORES: usize = MAX_SCORE as usize + 1;
/// Points of the targets 1, 2, 3 (index 0, 1, 2).
pub const TARGET_POINTS: [u8; 3] = [1, 2, 3];
/// Number of targets (aiming behaviours).
pub const TARGETS: usize = TARGET_POINTS.len();
/// Reward of busting (going above [`MAX_SCORE`]).
pub const BUST_REWARD: i8 = -10;

/// A behaviour of the strategy level, in tie-breaking order (a later variant wins a tie).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Behaviour {
    /// Aim at target 1 (1 point).
    Aim1,
    /// Aim at target 2 (2 points).
    Aim2,
    /// Aim at target 3 (3 points).
    Aim3,
    /// Stop and keep the score.
    Stand,
}

impl Behaviour {
    /// Every behaviour, in tie-breaking order.
    pub const ALL: [Behaviour; 4] = [Self::Aim1, Self::Aim2, Self::Aim3, Self::Stand];

    /// 0, 1, 2, 3 for aim-1, aim-2, aim-3, stand.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The behaviour of an index 0..=3.
    pub fn from_index(i: usize) -> Option<Self> {
        Self::ALL.get(i).copied()
    }

    /// The target index 0..3 aimed at, or `None` for stand.
    pub fn target(self) -> Option<usize> {
        match self {
            Self::Stand => None,
            b => Some(b.index()),
        }
    }
}

/// What a hit of target `target` (0..3) does to `score`: the new score, or `None` for a bust.
/// Errors: target or score out of range ([`StrategyError::DimensionMismatch`]).
pub fn score_after_hit(score: u8, target: usize) -> Result<Option<u8>, StrategyError> {
    if score > MAX_SCORE || target >= TARGETS {
        return Err(StrategyError::DimensionMismatch);
    }
    let s = score + TARGET_POINTS[target];
    Ok(if s > MAX_SCORE { None } else { Some(s) })
}

/// An optimal policy of the score MDP and its value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Policy<T> {
    behaviour: [Behaviour; SCORES],
    value: [T; SCORES],
    improvements: usize,
}

impl<T: Real> Policy<T> {
    /// The behaviour at `score` (0..=10); `None` above 10.
    pub fn behaviour(&self, score: u8) -> Option<Behaviour> {
        self.behaviour.get(usize::from(score)).copied()
    }

    /// The expected final reward from `score` under this policy; `None` above 10.
    pub fn value(&self, score: u8) -> Option<T> {
        self.value.get(usize::from(score)).copied()
    }

    /// All behaviours, by score.
    pub fn behaviours(&self) -> &[Behaviour; SCORES] {
        &self.behaviour
    }

    /// All values, by score.
    pub fn values(&self) -> &[T; SCORES] {
        &self.value
    }

    /// Number of improvement steps policy iteration took (≥ 1: the last one changes nothing).
    pub fn improvements(&self) -> usize {
        self.improvements
    }
}

fn check(p: &TransitionMatrix<impl Real>, discount: impl Real) -> Result<(), StrategyError> {
    if p.targets() != TARGETS {
        return Err(StrategyError::DimensionMismatch);
    }
    if !discount.is_finite() {
        return Err(StrategyError::NotFinite);
    }
    if discount <= Real::ZERO || discount > Real::ONE {
        return Err(StrategyError::BadProbability);
    }
    Ok(())
}

/// The one-step value Q(s, b) = r(s, b) + γ Σ_{s'} P(s' | s, b) V(s') of behaviour `b` at
/// `score` against the values `v` of the scores (bust and stand are terminal, value 0 after
/// their reward). The ordinary Bellman backup, for checking a solution.
pub fn q_value<T: Real>(
    p: &TransitionMatrix<T>,
    v: &[T; SCORES],
    score: u8,
    b: Behaviour,
    discount: T,
) -> Result<T, StrategyError> {
    check(p, discount)?;
    if score > MAX_SCORE {
        return Err(StrategyError::DimensionMismatch);
    }
    let s = usize::from(score);
    let Some(bi) = b.target() else {
        return Ok(T::from_usize(s));
    };
    let mut q = p.miss(bi) * discount * v[s];
    for o in 0..TARGETS {
        q += p.hit(bi, o)
            * match score_after_hit(score, o)? {
                Some(n) => discount * v[usize::from(n)],
                None => T::from_f64(f64::from(BUST_REWARD)),
            };
    }
    Ok(q)
}

/// Q̃(s, b) of the module docs, against the values of the higher scores.
fn q_commit<T: Real>(p: &TransitionMatrix<T>, v: &[T; SCORES], s: usize, b: Behaviour, g: T) -> T {
    let Some(bi) = b.target() else {
        return T::from_usize(s);
    };
    let mut num = T::ZERO;
    for o in 0..TARGETS {
        let n = s + usize::from(TARGET_POINTS[o]);
        num += p.hit(bi, o)
            * if n <= usize::from(MAX_SCORE) {
                g * v[n]
            } else {
                T::from_f64(f64::from(BUST_REWARD))
            };
    }
    let den = T::ONE - g * p.miss(bi);
    if den <= T::ZERO {
        T::ZERO
    } else {
        num / den
    }
}

/// Exact policy evaluation of `pi` (module docs), from score 10 down.
fn evaluate<T: Real>(p: &TransitionMatrix<T>, pi: &[Behaviour; SCORES], g: T) -> [T; SCORES] {
    let mut v = [T::ZERO; SCORES];
    for s in (0..SCORES).rev() {
        v[s] = q_commit(p, &v, s, pi[s], g);
    }
    v
}

/// Solves the score MDP for the transition probabilities `p` (3 targets; rows hit 1, 2, 3,
/// miss) and discount `discount` ∈ (0, 1] (the paper's game: 1) by policy iteration, starting
/// from "always stand". Ties go to the higher behaviour (module docs).
///
/// Errors: `p` not for 3 targets ([`StrategyError::DimensionMismatch`]); a discount not finite or
/// outside (0, 1]; [`StrategyError::NoConvergence`] if the policy still changes after 2 × 11 + 2
/// improvements (impossible by the triangular structure; reported rather than looping).
pub fn policy_iteration<T: Real>(
    p: &TransitionMatrix<T>,
    discount: T,
) -> Result<Policy<T>, StrategyError> {
    check(p, discount)?;
    let tol = T::from_f64(16.0 * 10.0) * T::EPSILON;
    let mut pi = [Behaviour::Stand; SCORES];
    for it in 1..=2 * SCORES + 2 {
        let v = evaluate(p, &pi, discount);
        if v.iter().any(|x| !x.is_finite()) {
            return Err(StrategyError::NotFinite);
        }
        let mut next = pi;
        for s in 0..SCORES {
            let mut best = Behaviour::Aim1;
            let mut best_q = q_commit(p, &v, s, best, discount);
            for &b in &Behaviour::ALL[1..] {
                let q = q_commit(p, &v, s, b, discount);
                // Later (higher) behaviours win ties.
                if q >= best_q - tol {
                    best = b;
                    best_q = best_q.max(q);
                }
            }
            next[s] = best;
        }
        if next == pi {
            return Ok(Policy {
                behaviour: pi,
                value: v,
                improvements: it,
            });
        }
        pi = next;
    }
    Err(StrategyError::NoConvergence)
}

/// max over scores of |V(s) − max_b Q(s, b)|: how far `policy`'s values are from satisfying the
/// Bellman optimality equation for `p` and `discount`.
pub fn bellman_residual<T: Real>(
    p: &TransitionMatrix<T>,
    policy: &Policy<T>,
    discount: T,
) -> Result<T, StrategyError> {
    let mut r = T::ZERO;
    for s in 0..=MAX_SCORE {
        let mut best = -T::MAX;
        for &b in &Behaviour::ALL {
            best = best.max(q_value(p, &policy.value, s, b, discount)?);
        }
        r = r.max((policy.value[usize::from(s)] - best).abs());
    }
    Ok(r)
}
