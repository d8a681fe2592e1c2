//! The dartboard: its fields, their centres, and the order of Around the Clock (paper sec. 3.2,
//! Fig. 9: the robot plays Around the Clock, hitting 1 to 20 and then the bull). Pure geometry,
//! cannot fail: a position off the board (or not finite) is [`Field::Miss`].

/// The numbers around a standard board, clockwise from the top as the thrower sees it.
pub const BOARD_NUMBERS: [u8; 20] = [
    20, 1, 18, 4, 13, 6, 10, 15, 2, 17, 3, 19, 7, 16, 8, 11, 14, 9, 12, 5,
];

/// Outer radius of the bull (the 25 ring, which we count as the bull's eye), m. Standard board
/// (World Darts Federation rules): inner bull 12.7 mm, outer bull 31.8 mm diameter.
pub const BULL_RADIUS_M: f64 = 0.0159;
/// Outer radius of the double ring: the scoring area, m (340 mm diameter).
pub const BOARD_RADIUS_M: f64 = 0.170;
/// Radius at which [`field_centre`] puts a number's field: the middle of its wedge between the
/// bull and the double ring.
pub const FIELD_CENTRE_RADIUS_M: f64 = 0.5 * (BULL_RADIUS_M + BOARD_RADIUS_M);

/// Where a dart landed on the board.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Field {
    /// Off the scoring area (or short of the wall).
    Miss,
    /// A numbered field 1..=20 (single, double or triple alike).
    Number(u8),
    /// The bull's eye (inner or outer bull).
    Bull,
}

impl Field {
    /// The code written to `curve.csv`: 0 miss, 1..20, 25 bull.
    pub fn code(self) -> u8 {
        match self {
            Field::Miss => 0,
            Field::Number(n) => n,
            Field::Bull => 25,
        }
    }
}

impl std::fmt::Display for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Field::Miss => write!(f, "a miss"),
            Field::Number(n) => write!(f, "field {n}"),
            Field::Bull => write!(f, "the bull"),
        }
    }
}

/// The field at board position `(h, v)` (metres from the bull; `h` to the thrower's left).
pub fn field_at(h: f64, v: f64) -> Field {
    if !(h.is_finite() && v.is_finite()) {
        return Field::Miss;
    }
    let r = h.hypot(v);
    if r <= BULL_RADIUS_M {
        return Field::Bull;
    }
    if r > BOARD_RADIUS_M {
        return Field::Miss;
    }
    // Clockwise from the top as seen by the thrower: the thrower's right is -h.
    let theta = (-h).atan2(v).rem_euclid(std::f64::consts::TAU);
    let sector = std::f64::consts::PI / 10.0;
    let idx = ((theta + sector / 2.0) / sector).floor() as usize % 20;
    Field::Number(BOARD_NUMBERS[idx])
}

/// Centre of a field on the board, `(h, v)` in metres: for 1..=20 the middle of its wedge, for
/// [`Field::Bull`] (or anything else) the bull.
pub fn field_centre(field: Field) -> [f64; 2] {
    match field {
        Field::Number(n) => match BOARD_NUMBERS.iter().position(|&b| b == n) {
            Some(i) => {
                let theta = i as f64 * std::f64::consts::PI / 10.0;
                [
                    -FIELD_CENTRE_RADIUS_M * theta.sin(),
                    FIELD_CENTRE_RADIUS_M * theta.cos(),
                ]
            }
            None => [0.0, 0.0],
        },
        _ => [0.0, 0.0],
    }
}

/// The order of Around the Clock: 1 to 20, then the bull.
pub fn around_the_clock() -> [Field; 21] {
    std::array::from_fn(|i| {
        if i < 20 {
            Field::Number(i as u8 + 1)
        } else {
            Field::Bull
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields() {
        for f in around_the_clock() {
            let c = field_centre(f);
            assert_eq!(field_at(c[0], c[1]), f);
        }
        assert_eq!(field_at(0.0, 0.1), Field::Number(20));
        assert_eq!(field_at(0.0, -0.1), Field::Number(3));
        // The thrower's right is -h: 6 is at 3 o'clock.
        assert_eq!(field_at(-0.1, 0.0), Field::Number(6));
        assert_eq!(field_at(0.0, 0.2), Field::Miss);
    }
}
