//! First-order jets: a value with its interaction row, carried through arithmetic.
//!
//! Evaluating a feature on jets seeded with `(mu_ij, L_mu_ij)` gives the feature and its
//! interaction row by the chain rule, exactly (forward-mode differentiation), so the long
//! C-invariant polynomials need no hand-expanded derivatives.

use super::interaction::Row;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A value `v` with its derivative row `d` (`dv/dt = d (v, w)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet {
    /// The value.
    pub v: f64,
    /// Its interaction row.
    pub d: Row,
}

impl Jet {
    /// A jet from a value and its row.
    pub fn new(v: f64, d: Row) -> Self {
        Self { v, d }
    }

    /// A constant (zero row).
    pub fn constant(v: f64) -> Self {
        Self { v, d: Row::zeros() }
    }

    /// `self^e` for a real exponent (`self > 0`).
    pub fn powf(self, e: f64) -> Self {
        Self {
            v: self.v.powf(e),
            d: self.d * (e * self.v.powf(e - 1.0)),
        }
    }

    /// Square root (`self > 0`).
    pub fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        Self {
            v: s,
            d: self.d * (0.5 / s),
        }
    }

    /// `atan2(self, x)` with its derivative.
    pub fn atan2(self, x: Jet) -> Self {
        let r2 = self.v * self.v + x.v * x.v;
        Self {
            v: self.v.atan2(x.v),
            d: (self.d * x.v - x.d * self.v) / r2,
        }
    }

    /// `self^2`.
    pub fn sq(self) -> Self {
        self * self
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet::new(self.v + o.v, self.d + o.d)
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        Jet::new(self.v - o.v, self.d - o.d)
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet::new(self.v * o.v, self.d * o.v + o.d * self.v)
    }
}

impl Div for Jet {
    type Output = Jet;
    fn div(self, o: Jet) -> Jet {
        Jet::new(self.v / o.v, (self.d * o.v - o.d * self.v) / (o.v * o.v))
    }
}

impl Mul<Jet> for f64 {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet::new(self * o.v, o.d * self)
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        Jet::new(-self.v, -self.d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jet_rules_match_hand_derivatives() {
        let x = Jet::new(2.0, Row::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0));
        let y = Jet::new(3.0, Row::new(0.0, 1.0, 0.0, 0.0, 0.0, 0.0));
        // f = x^2 y / sqrt(x + y): df/dx = 2xy/s - x^2 y/(2 s^3), df/dy = x^2/s - x^2 y /(2 s^3).
        let f = x.sq() * y / (x + y).sqrt();
        let s = 5f64.sqrt();
        assert!((f.v - 12.0 / s).abs() < 1e-14);
        assert!((f.d[0] - (12.0 / s - 6.0 / s.powi(3))).abs() < 1e-14);
        assert!((f.d[1] - (4.0 / s - 6.0 / s.powi(3))).abs() < 1e-14);
        let a = y.atan2(x);
        assert!((a.d[0] + 3.0 / 13.0).abs() < 1e-15 && (a.d[1] - 2.0 / 13.0).abs() < 1e-15);
    }
}
