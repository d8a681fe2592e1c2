//! The table, the net and the ball's rebound from the table.
//!
//! Coordinates of the whole simulation (metres, world frame): the origin is on the floor below
//! the centre of the table; `x` runs across the table (positive to the robot's right as it faces
//! the opponent, i.e. its forehand side), `y` along the table from the robot towards the
//! opponent, `z` up. The net stands in the plane `y = 0`; the robot's half is `y < 0`.
//!
//! Dimensions are the ITTF's (ITTF Handbook, "The Laws of Table Tennis", rule 2.1 "The Table"
//! and rule 2.2 "The Net Assembly"; rule 2.3 "The Ball"):
//! - 2.1.1: the upper surface is a rectangle 2.74 m long and 1.525 m wide, in a horizontal
//!   plane 76 cm above the floor;
//! - 2.1.3: it "shall yield a uniform bounce of about 23 cm when a standard ball is dropped on
//!   to it from a height of 30 cm", i.e. a vertical restitution `sqrt(23/30) ≈ 0.876`;
//! - 2.2.2/2.2.3: the net's top is 15.25 cm above the playing surface and its posts stand
//!   15.25 cm outside the side lines;
//! - 2.3.1/2.3.2: the ball is a sphere of 40 mm diameter and weighs 2.7 g.
//!
//! # Rebound model (a choice; spin is not modelled)
//! At contact (the ball's centre one radius above the surface, inside the table's outline) the
//! vertical velocity is reversed and scaled by [`TABLE_RESTITUTION`] = 0.88 and each horizontal
//! component is scaled by [`TABLE_TANGENTIAL`] = 0.75:
//! `v' = (0.75 vx, 0.75 vy, −0.88 vz)`. 0.88 is the value of the table-tennis robotics literature
//! (it matches rule 2.1.3's 0.876); the tangential factor is chosen inside the range 0.6-1 that
//! bounds a Coulomb-friction impact of a non-spinning hollow ball (1: frictionless, 0.6: the
//! ball leaves rolling, `v_t' = v_t / (1 + 2/3)` for a thin shell), at the value of the
//! linear rebound models fitted to measured bounces of non-spinning balls (Nakashima et al.
//! 2010, "Modeling of rebound phenomenon of a rigid ball with friction and elastic effects",
//! ACC; their fitted horizontal coefficients lie around 0.7-0.8).

/// Length of the table along `y`, m (ITTF rule 2.1.1).
pub const TABLE_LENGTH_M: f64 = 2.74;
/// Width of the table along `x`, m (ITTF rule 2.1.1).
pub const TABLE_WIDTH_M: f64 = 1.525;
/// Height of the playing surface above the floor, m (ITTF rule 2.1.1).
pub const TABLE_HEIGHT_M: f64 = 0.76;
/// Height of the net's top above the playing surface, m (ITTF rule 2.2.3).
pub const NET_HEIGHT_M: f64 = 0.1525;
/// How far the net posts stand outside each side line, m (ITTF rule 2.2.2).
pub const NET_OVERHANG_M: f64 = 0.1525;
/// Radius of the ball, m (ITTF rule 2.3.1: 40 mm diameter). The ball flies as a point mass
/// (its centre); the radius only places the contact with the table, the net and the floor.
pub const BALL_RADIUS_M: f64 = 0.020;
/// Vertical restitution of the table (module docs: literature value, ITTF rule 2.1.3 gives 0.876).
pub const TABLE_RESTITUTION: f64 = 0.88;
/// Factor on the horizontal velocity at a table bounce (module docs: chosen).
pub const TABLE_TANGENTIAL: f64 = 0.75;

/// Height of the ball's centre when it touches the playing surface, m.
pub const CONTACT_HEIGHT_M: f64 = TABLE_HEIGHT_M + BALL_RADIUS_M;

/// `y` of the robot's end line, m.
pub const ROBOT_END_Y_M: f64 = -0.5 * TABLE_LENGTH_M;
/// `y` of the opponent's end line, m.
pub const OPPONENT_END_Y_M: f64 = 0.5 * TABLE_LENGTH_M;

/// A half of the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Half {
    /// `y < 0`: the robot's side.
    Robot,
    /// `y > 0`: the opponent's side (where a return must land).
    Opponent,
}

/// The half of the table below `(x, y)`, or `None` outside the table's outline (a ball on the
/// centre line `y = 0` counts as the opponent's).
pub fn half_at(x_m: f64, y_m: f64) -> Option<Half> {
    if !(x_m.abs() <= 0.5 * TABLE_WIDTH_M && y_m.abs() <= 0.5 * TABLE_LENGTH_M) {
        return None;
    }
    Some(if y_m < 0.0 {
        Half::Robot
    } else {
        Half::Opponent
    })
}

/// True when a ball whose centre crosses the net's plane at `(x, z)` touches the net (its
/// bottom below the net's top, within the net's width including the posts' overhang, above the
/// floor).
pub fn touches_net(x_m: f64, z_m: f64) -> bool {
    x_m.abs() <= 0.5 * TABLE_WIDTH_M + NET_OVERHANG_M + BALL_RADIUS_M
        && z_m - BALL_RADIUS_M < TABLE_HEIGHT_M + NET_HEIGHT_M
        && z_m > 0.0
}

/// The velocity just after a bounce on the table (module docs): `(0.75 vx, 0.75 vy, −0.88 vz)`.
pub fn rebound(v: [f64; 3]) -> [f64; 3] {
    [
        TABLE_TANGENTIAL * v[0],
        TABLE_TANGENTIAL * v[1],
        -TABLE_RESTITUTION * v[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halves_and_outline() {
        assert_eq!(half_at(0.0, -0.1), Some(Half::Robot));
        assert_eq!(half_at(0.7, 1.3), Some(Half::Opponent));
        assert_eq!(half_at(0.0, -1.38), None);
        assert_eq!(half_at(0.77, 0.5), None);
        assert_eq!(half_at(f64::NAN, 0.0), None);
    }

    #[test]
    fn net_and_rebound() {
        assert!(touches_net(0.0, TABLE_HEIGHT_M + 0.1));
        assert!(!touches_net(
            0.0,
            TABLE_HEIGHT_M + NET_HEIGHT_M + BALL_RADIUS_M + 1e-3
        ));
        assert!(!touches_net(1.2, TABLE_HEIGHT_M + 0.1));
        let v = rebound([1.0, -4.0, -3.0]);
        assert_eq!(v, [0.75, -3.0, 0.88 * 3.0]);
        // ITTF 2.1.3: a 30 cm drop bounces to about 23 cm; e² h = 0.88² · 0.30 = 0.232 m.
        let h = TABLE_RESTITUTION * TABLE_RESTITUTION * 0.30;
        assert!((h - 0.23).abs() < 0.01, "{h}");
    }
}
