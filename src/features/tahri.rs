//! The Tahri-Chaumette 2005 feature set as ViSP's `vpFeatureMomentCommon` builds it
//! (docs/reference.md section 3), in normalized coordinates, and Chaumette 2004's `Px, Py`.
//!
//! `xn = an xg, yn = an yg, an = Z* sqrt(a*/a), alpha`, then `Sx, Sy` for a symmetric object
//! or the C-invariants `C4 = I7/I6, C6 = I9/I6` for a non-symmetric one
//! (`vpMomentCInvariant` values 3 and 5). Interaction rows come from the central-moment rows
//! by the chain rule, carried by [`Jet`]s; ViSP's dense `xn` row has a known error
//! (`Xnvx = -An C - A Xn - B Yn` where the chain rule gives `-An C - A Xn / 2 - B Yn`) that is
//! therefore not reproduced.

use super::interaction::{self, NormalizedMoments};
use super::jet::Jet;
use super::{FeatureError, Plane, thesis::ALPHA_TOLERANCE};
use nalgebra::{Matrix2x6, Matrix6};

/// ViSP's default threshold on third-order central moments (normalized units) below which
/// an object is declared symmetric (`vpMomentAlpha`).
pub const SYMMETRY_THRESHOLD: f64 = 1e-6;

/// Which pair of features drives the rotations about `x` and `y`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TahriPair {
    /// `Sx, Sy` (`vpMomentCInvariant` values 10, 11): the object is symmetric.
    SxSy,
    /// `C4, C6` (`vpMomentCInvariant` values 3, 5): the object is not symmetric.
    C4C6,
}

/// The desired (reference) object of the set: its area, depth and orientation data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TahriReference {
    /// Desired area `a*` (normalized units, `m00`).
    pub area: f64,
    /// Desired depth `Z*` (metres).
    pub depth: f64,
    /// Desired third-order central moments `(mu30, mu21, mu12, mu03)` (ViSP
    /// `vpMomentCommon::getMu3`) and desired alpha; `None`: alpha stays in `[-pi/2, pi/2]` and
    /// the symmetry test uses the current object.
    pub orientation: Option<([f64; 4], f64)>,
    /// Symmetry threshold on the `|mu3|` (default [`SYMMETRY_THRESHOLD`]).
    pub symmetry_threshold: f64,
}

impl TahriReference {
    /// A reference with area `a*` (normalized) and depth `Z*` (m), both finite and > 0.
    pub fn new(area: f64, depth: f64) -> Result<Self, FeatureError> {
        for (name, value) in [("area", area), ("depth", depth)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(FeatureError::InvalidReference { name, value });
            }
        }
        Ok(Self {
            area,
            depth,
            orientation: None,
            symmetry_threshold: SYMMETRY_THRESHOLD,
        })
    }

    /// The reference of a desired object seen at depth `Z*` (ViSP's `getSurface`, `getMu3`,
    /// `getAlpha`).
    pub fn of_desired(m: &NormalizedMoments, depth: f64) -> Result<Self, FeatureError> {
        let mut r = Self::new(m.m00, depth)?;
        let alpha = 0.5 * (2.0 * m.mu[1][1]).atan2(m.mu[2][0] - m.mu[0][2]);
        r.orientation = Some((mu3(m), alpha));
        Ok(r)
    }

    fn symmetric(&self, current: &NormalizedMoments) -> bool {
        let mu = self
            .orientation
            .map(|o| o.0)
            .unwrap_or_else(|| mu3(current));
        mu.iter().all(|v| v.abs() <= self.symmetry_threshold)
    }
}

fn mu3(m: &NormalizedMoments) -> [f64; 4] {
    [m.mu[3][0], m.mu[2][1], m.mu[1][2], m.mu[0][3]]
}

fn binom(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// ViSP's `vpMomentAlpha::compute` for a non-symmetric reference: rotate the third-order
/// moments by `alpha - alpha*` and, if a significant one has the opposite sign of the
/// reference's, move alpha by `pi` (so it lives in `[-pi, pi]`).
fn disambiguate(
    alpha: f64,
    m: &NormalizedMoments,
    mu3_ref: &[f64; 4],
    alpha_ref: f64,
    thr: f64,
) -> f64 {
    let (r11, r12) = ((alpha - alpha_ref).cos(), (alpha - alpha_ref).sin());
    let (r21, r22) = (-r12, r11);
    let mut rot = [0f64; 4];
    for (idx, (i, j)) in [(3usize, 0usize), (2, 1), (1, 2), (0, 3)]
        .into_iter()
        .enumerate()
    {
        for k in 0..=i {
            for l in 0..=j {
                rot[idx] += binom(i, k)
                    * binom(j, l)
                    * r11.powi(k as i32)
                    * r21.powi(l as i32)
                    * r12.powi((i - k) as i32)
                    * r22.powi((j - l) as i32)
                    * m.mu[k + l][i + j - k - l];
            }
        }
    }
    let mut sum = 0.0;
    let mut flip = false;
    for k in 0..4 {
        if rot[k].abs() > thr && mu3_ref[k].abs() > thr && rot[k] * mu3_ref[k] < 0.0 {
            flip = true;
        }
        sum += (rot[k] * mu3_ref[k]).abs();
    }
    if flip && sum >= f64::EPSILON {
        if alpha < 0.0 {
            alpha + std::f64::consts::PI
        } else {
            alpha - std::f64::consts::PI
        }
    } else {
        alpha
    }
}

/// The six Tahri-Chaumette features (normalized units).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TahriFeatures {
    /// `xn = an xg`.
    pub xn: f64,
    /// `yn = an yg`.
    pub yn: f64,
    /// `an = Z* sqrt(a*/a)` (metres).
    pub an: f64,
    /// Orientation (radians), disambiguated as ViSP does.
    pub alpha: f64,
    /// `Sx` or `C4`.
    pub r1: f64,
    /// `Sy` or `C6`.
    pub r2: f64,
    /// Which pair `r1, r2` are.
    pub pair: TahriPair,
}

struct Seeds {
    m00: Jet,
    xg: Jet,
    yg: Jet,
    mu: [[Jet; 4]; 4],
}

fn seeds(m: &NormalizedMoments, plane: &Plane) -> Result<Seeds, FeatureError> {
    let (lx, ly) = interaction::centroid(m, plane)?;
    let mut mu = [[Jet::constant(0.0); 4]; 4];
    for i in 0..4 {
        for j in 0..4 - i {
            mu[i][j] = Jet::new(m.mu[i][j], interaction::central_moment(m, i, j, plane)?);
        }
    }
    Ok(Seeds {
        m00: mu[0][0],
        xg: Jet::new(m.xg, lx),
        yg: Jet::new(m.yg, ly),
        mu,
    })
}

/// `(c1, s1, c2, s2, I3)` of ViSP's `vpMomentCInvariant::computeI`.
fn harmonics(u: &[[Jet; 4]; 4]) -> (Jet, Jet, Jet, Jet, Jet) {
    let c1 = u[2][0] - u[0][2];
    let s1 = 2.0 * u[1][1];
    let c2 = u[0][3] - 3.0 * u[2][1];
    let s2 = u[3][0] - 3.0 * u[1][2];
    (c1, s1, c2, s2, u[2][0] + u[0][2])
}

fn check(j: &[Jet], what: &'static str) -> Result<(), FeatureError> {
    if j.iter()
        .all(|x| x.v.is_finite() && x.d.iter().all(|d| d.is_finite()))
    {
        Ok(())
    } else {
        Err(FeatureError::NotFinite(what))
    }
}

impl TahriFeatures {
    fn jets(
        m: &NormalizedMoments,
        r: &TahriReference,
        plane: &Plane,
    ) -> Result<([Jet; 6], TahriPair), FeatureError> {
        TahriReference::new(r.area, r.depth)?;
        if !(m.m00 > 0.0 && m.m00.is_finite()) {
            return Err(FeatureError::NoObject);
        }
        let s = seeds(m, plane)?;
        let (c1, s1, c2, s2, i3) = harmonics(&s.mu);
        if i3.v.is_nan() || i3.v <= 0.0 {
            return Err(FeatureError::ZeroSpread);
        }
        if c1.v.hypot(s1.v) <= ALPHA_TOLERANCE * i3.v {
            return Err(FeatureError::AlphaUndefined);
        }
        let an = (r.depth * r.area.sqrt()) * s.m00.powf(-0.5);
        let mut alpha = 0.5 * s1.atan2(c1);
        let symmetric = r.symmetric(m);
        if let (false, Some((mu3_ref, alpha_ref))) = (symmetric, r.orientation) {
            alpha.v = disambiguate(alpha.v, m, &mu3_ref, alpha_ref, r.symmetry_threshold);
        }
        let (r1, r2, pair) = if symmetric {
            let c3 = c1.sq() - s1.sq();
            let s3 = 2.0 * s1 * c1;
            let i1 = c1.sq() + s1.sq();
            let k = i1 * i3.powf(1.5) / s.m00.sqrt();
            (
                (c2 * c3 + s2 * s3) / k,
                (s2 * c3 - c2 * s3) / k,
                TahriPair::SxSy,
            )
        } else {
            let (c4, c6) = c_invariants(&s.mu)?;
            (c4, c6, TahriPair::C4C6)
        };
        let out = [an * s.xg, an * s.yg, an, alpha, r1, r2];
        check(&out, "Tahri-Chaumette feature")?;
        Ok((out, pair))
    }

    /// The features of an object with normalized moments `m` against the reference `r`.
    /// Errors: no object, `mu20 + mu02 = 0`, alpha undefined, `I6 = 0` for `C4, C6`,
    /// an invalid reference.
    pub fn from_moments(m: &NormalizedMoments, r: &TahriReference) -> Result<Self, FeatureError> {
        // The values do not depend on the plane; any valid one seeds the jets.
        let p = Plane {
            a: 0.0,
            b: 0.0,
            c: 1.0,
        };
        let (j, pair) = Self::jets(m, r, &p)?;
        Ok(Self {
            xn: j[0].v,
            yn: j[1].v,
            an: j[2].v,
            alpha: j[3].v,
            r1: j[4].v,
            r2: j[5].v,
            pair,
        })
    }

    /// The 6x6 interaction matrix, rows `xn, yn, an, alpha, r1, r2`, columns
    /// `vx vy vz wx wy wz`, for the object plane `1/Z = A x + B y + C` (normalized).
    pub fn interaction(
        m: &NormalizedMoments,
        r: &TahriReference,
        plane: &Plane,
    ) -> Result<Matrix6<f64>, FeatureError> {
        let plane = Plane::new(plane.a, plane.b, plane.c)?;
        m.inverse_depth_at_centroid(&plane)?;
        let (j, _) = Self::jets(m, r, &plane)?;
        Ok(Matrix6::from_rows(&j.map(|x| x.d)))
    }

    /// The features as an array in the set's order.
    pub fn to_array(&self) -> [f64; 6] {
        [self.xn, self.yn, self.an, self.alpha, self.r1, self.r2]
    }
}

/// `C4 = I7/I6` and `C6 = I9/I6` of `vpMomentCInvariant::computeI` (Tahri 2005).
fn c_invariants(u: &[[Jet; 4]; 4]) -> Result<(Jet, Jet), FeatureError> {
    let (m30, m21, m12, m03) = (u[3][0], u[2][1], u[1][2], u[0][3]);
    let k = |c: f64, x: Jet| c * x;
    let i6 = k(3.0, m12.powi4())
        + k(2.0, m30 * m12.powi3())
        + (k(3.0, m30.sq()) - k(6.0, m03 * m21)) * m12.sq()
        - k(6.0, m30 * m21 * (m21 + m03) * m12)
        + k(2.0, m30.sq() * m03.sq())
        + k(2.0, m21.powi3() * m03)
        + k(3.0, m21.sq() * m03.sq())
        + k(3.0, m21.powi4());
    let i7 = (k(3.0, m21) + k(2.0, m03)) * m12.powi3()
        + k(3.0, m30 * (m03 + k(2.0, m21)) * m12.sq())
        - k(3.0, m21 * (m30 + m03 + m21) * (m03 + m21 - m30) * m12)
        + m30 * (m03.powi3() - m30.sq() * m03 - k(2.0, m21.powi3()) - k(3.0, m03 * m21.sq()));
    let omicron = m03.sq() + k(3.0, m03 * m21) + m30 * (m30 + k(3.0, m12));
    let i9 = omicron.sq();
    // I6 is of degree 4 in the third-order moments (scale M1^(5/4) each): below this it is
    // made of round-off, as for a centrally symmetric object.
    let m1 = u[2][0].v + u[0][2].v;
    if !i6.v.is_finite() || i6.v.abs() <= 1e-32 * m1.powi(5) {
        return Err(FeatureError::InvariantUndefined);
    }
    Ok((i7 / i6, i9 / i6))
}

trait Powers {
    fn powi3(self) -> Self;
    fn powi4(self) -> Self;
}

impl Powers for Jet {
    fn powi3(self) -> Self {
        self.sq() * self
    }
    fn powi4(self) -> Self {
        self.sq().sq()
    }
}

/// Chaumette 2004's rotation invariants `Px = I1 / I3^2`, `Py = a I2 / I3^3`
/// (`vpMomentCInvariant` values 12, 13), for the thesis' Table 3-1 comparison.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChaumettePxPy {
    /// `Px`.
    pub px: f64,
    /// `Py`.
    pub py: f64,
}

impl ChaumettePxPy {
    fn jets(m: &NormalizedMoments, plane: &Plane) -> Result<[Jet; 2], FeatureError> {
        if !(m.m00 > 0.0 && m.m00.is_finite()) {
            return Err(FeatureError::NoObject);
        }
        let s = seeds(m, plane)?;
        let (c1, s1, c2, s2, i3) = harmonics(&s.mu);
        if i3.v.is_nan() || i3.v <= 0.0 {
            return Err(FeatureError::ZeroSpread);
        }
        let px = (c1.sq() + s1.sq()) / i3.sq();
        let py = s.m00 * (c2.sq() + s2.sq()) / (i3.sq() * i3);
        let out = [px, py];
        check(&out, "Px, Py")?;
        Ok(out)
    }

    /// `Px, Py` of normalized moments (invariant to the unit, so pixels give the same).
    pub fn from_moments(m: &NormalizedMoments) -> Result<Self, FeatureError> {
        let [px, py] = Self::jets(
            m,
            &Plane {
                a: 0.0,
                b: 0.0,
                c: 1.0,
            },
        )?;
        Ok(Self { px: px.v, py: py.v })
    }

    /// Their 2x6 interaction matrix for the plane `1/Z = A x + B y + C`.
    pub fn interaction(
        m: &NormalizedMoments,
        plane: &Plane,
    ) -> Result<Matrix2x6<f64>, FeatureError> {
        let plane = Plane::new(plane.a, plane.b, plane.c)?;
        m.inverse_depth_at_centroid(&plane)?;
        let [px, py] = Self::jets(m, &plane)?;
        Ok(Matrix2x6::from_rows(&[px.d, py.d]))
    }
}
