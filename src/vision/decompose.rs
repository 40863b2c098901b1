//! The disk as a Minkowski sum of cheap factors: the plan every fast morphology follows
//! (docs/reference.md section 2.2).
//!
//! Erosion (dilation) by a Minkowski sum `A (+) B` is erosion by `B` of the erosion by `A`, so a
//! disk written as a sum of a square-with-tips and a few two-point sets costs a handful of
//! min/max operations per pixel instead of one per disk pixel. For `r = 10` (317 pixels):
//!
//! `D10 = (-5, 0) + Q(4, 5) (+) {0,(2,1)} (+) {0,(2,-1)} (+) {0,(1,2)} (+) {0,(1,-2)}
//!        (+) {0,(1,1)} (+) {0,(1,1)} (+) {0,(1,-1)} (+) {0,(1,-1)}`
//!
//! with `Q(4, 5)` the 9x9 square plus the tips `(+-5, 0)`, `(0, +-5)`: 4 + 4 (separable square)
//! + 4 (tips) + 8 (pairs) = 20 operations per pixel and pass.
//!
//! The border rule (only in-image pixels take part) survives the chain when the image is
//! extended with the neutral value (255 for erosion, 0 for dilation) and every intermediate is
//! computed on the image domain padded by the reach of the factors still to come:
//! [`erode`] and [`dilate`] here are that chain written plainly, the twin that the fast CPU path
//! and the shaders are checked against.
//!
//! The factor lists come from [`TABLE`], one entry per radius `0..=MAX_TABLE_RADIUS`; each entry
//! is checked pixel for pixel against the disk (and against an exhaustive search of the same
//! family) by this module's tests. Radii without an entry keep the chord scheme.

use image::GrayImage;

/// One factor of a Minkowski-sum decomposition of a flat structuring element.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Factor {
    /// The square `[-half, half]^2` united with the four tips `(+-tip, 0)`, `(0, +-tip)`,
    /// `tip >= half` (`tip == half`: the plain square; `half = 0, tip = 1`: the 5-point cross).
    /// Centred on the origin. Erosion by it is the minimum of the erosion by the square
    /// (separable: a `2 half + 1` wide row line, then a column line) and the four tip pixels.
    SquareTips {
        /// Half side of the square.
        half: u32,
        /// Distance of the four tips from the centre (`>= half`).
        tip: u32,
    },
    /// The two points `{(0, 0), (dx, dy)}`: one min/max of the image and its shift.
    Pair {
        /// Horizontal offset of the second point.
        dx: i32,
        /// Vertical offset of the second point.
        dy: i32,
    },
}

impl Factor {
    /// The factor's points.
    pub fn points(&self) -> Vec<(i32, i32)> {
        match *self {
            Factor::SquareTips { half, tip } => {
                let (h, t) = (half as i32, tip as i32);
                let mut p: Vec<(i32, i32)> = (-h..=h)
                    .flat_map(|y| (-h..=h).map(move |x| (x, y)))
                    .collect();
                if t > h {
                    p.extend([(t, 0), (-t, 0), (0, t), (0, -t)]);
                }
                p
            }
            Factor::Pair { dx, dy } => vec![(0, 0), (dx, dy)],
        }
    }

    /// Min/max operations per pixel that one erosion (or dilation) by this factor costs: a
    /// `w`-wide line by doubling shifts is `ceil(log2 w)` operations per direction.
    pub fn ops_per_pixel(&self) -> u32 {
        match *self {
            Factor::SquareTips { half, tip } => {
                2 * line_ops(2 * half + 1) + if tip > half { 4 } else { 0 }
            }
            Factor::Pair { .. } => 1,
        }
    }

    /// How far the factor reaches from the origin.
    pub fn reach(&self) -> Reach {
        match *self {
            Factor::SquareTips { half, tip } => {
                let t = half.max(tip);
                Reach {
                    left: t,
                    right: t,
                    up: t,
                    down: t,
                }
            }
            Factor::Pair { dx, dy } => Reach {
                left: (-dx).max(0) as u32,
                right: dx.max(0) as u32,
                up: (-dy).max(0) as u32,
                down: dy.max(0) as u32,
            },
        }
    }
}

/// Operations for a line of `w` pixels by doubling shifts (1, 2, 4, ..., then the rest).
fn line_ops(w: u32) -> u32 {
    let (mut covered, mut ops) = (1u32, 0u32);
    while covered < w {
        covered = (2 * covered).min(w);
        ops += 1;
    }
    ops
}

/// The extent of a structuring element: it lies in `[-left, right] x [-up, down]` (x to the
/// right, y down).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Reach {
    /// Largest `-dx`.
    pub left: u32,
    /// Largest `dx`.
    pub right: u32,
    /// Largest `-dy`.
    pub up: u32,
    /// Largest `dy`.
    pub down: u32,
}

impl Reach {
    /// The reach of a Minkowski sum: the reaches add.
    pub fn plus(self, o: Reach) -> Reach {
        Reach {
            left: self.left + o.left,
            right: self.right + o.right,
            up: self.up + o.up,
            down: self.down + o.down,
        }
    }
}

/// A structuring element written as `shift + factors[0] (+) factors[1] (+) ...`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Decomposition {
    /// The factors, in the order the chain applies them (any order gives the same result).
    pub factors: Vec<Factor>,
    /// The translation applied to the sum (integer: the pair offsets sum to an even vector).
    pub shift: (i32, i32),
}

impl Decomposition {
    /// The set the sum gives, sorted by `(dy, dx)`.
    pub fn points(&self) -> Vec<(i32, i32)> {
        let mut set = vec![self.shift];
        for f in &self.factors {
            let fp = f.points();
            let mut next: Vec<(i32, i32)> = set
                .iter()
                .flat_map(|&(x, y)| fp.iter().map(move |&(u, v)| (x + u, y + v)))
                .collect();
            next.sort_unstable_by_key(|&(x, y)| (y, x));
            next.dedup();
            set = next;
        }
        set.sort_unstable_by_key(|&(x, y)| (y, x));
        set
    }

    /// Min/max operations per pixel and pass.
    pub fn ops_per_pixel(&self) -> u32 {
        self.factors.iter().map(Factor::ops_per_pixel).sum()
    }

    /// The reach of the whole element, the shift included.
    pub fn reach(&self) -> Reach {
        let r = self
            .factors
            .iter()
            .fold(Reach::default(), |acc, f| acc.plus(f.reach()));
        let (sx, sy) = self.shift;
        // The shift moves the extent; the element stays inside [-left, right] x [-up, down].
        Reach {
            left: (r.left as i32 - sx).max(0) as u32,
            right: (r.right as i32 + sx).max(0) as u32,
            up: (r.up as i32 - sy).max(0) as u32,
            down: (r.down as i32 + sy).max(0) as u32,
        }
    }
}

/// Largest radius [`TABLE`] covers.
pub const MAX_TABLE_RADIUS: u32 = 30;

/// One radius' decomposition in the family this module uses: `Q(half, tip)` plus `a` copies of
/// each of `(2,1), (2,-1), (1,2), (1,-2)`, `b` copies of each of `(1,1), (1,-1)` and `e` copies
/// of each of `(3,1), (3,-1), (1,3), (1,-3)`, shifted back to the origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableEntry {
    /// Half side of the square.
    pub half: u32,
    /// Tip distance of `Q`.
    pub tip: u32,
    /// Copies of each `(2,+-1), (1,+-2)` pair.
    pub a: u32,
    /// Copies of each `(1,+-1)` pair.
    pub b: u32,
    /// Copies of each `(3,+-1), (1,+-3)` pair.
    pub e: u32,
}

const fn entry(half: u32, tip: u32, a: u32, b: u32, e: u32) -> Option<TableEntry> {
    Some(TableEntry { half, tip, a, b, e })
}

/// The cheapest decomposition of `disk(r)` in the family of [`TableEntry`], per radius; `None`
/// where the family has none (checked exhaustively by the tests).
pub const TABLE: [Option<TableEntry>; MAX_TABLE_RADIUS as usize + 1] = [
    entry(0, 0, 0, 0, 0), // 0: the single pixel
    entry(0, 1, 0, 0, 0), // 1: the cross
    entry(0, 1, 0, 1, 0),
    entry(2, 3, 0, 0, 0),
    entry(0, 1, 1, 0, 0),
    entry(3, 4, 0, 1, 0),
    entry(3, 4, 0, 2, 0),
    entry(3, 4, 0, 3, 0),
    entry(0, 1, 1, 0, 1),
    entry(4, 5, 0, 4, 0),
    entry(4, 5, 1, 2, 0), // 10: 20 operations
    entry(4, 5, 1, 3, 0),
    entry(4, 5, 1, 4, 0),
    None,
    entry(5, 6, 1, 5, 0),
    entry(5, 6, 2, 3, 0),
    entry(5, 6, 2, 4, 0),
    None,
    None,
    entry(6, 7, 2, 6, 0),
    entry(6, 7, 3, 4, 0),
    entry(6, 7, 3, 5, 0),
    None,
    None,
    entry(6, 7, 2, 7, 1),
    entry(7, 8, 4, 5, 0),
    None,
    None,
    None,
    None,
    None,
];

impl TableEntry {
    /// The factor list and shift this entry stands for.
    pub fn decomposition(&self) -> Decomposition {
        let mut factors = vec![Factor::SquareTips {
            half: self.half,
            tip: self.tip,
        }];
        let mut sum = (0i32, 0i32);
        let mut push = |v: (i32, i32), n: u32| {
            for _ in 0..n {
                factors.push(Factor::Pair { dx: v.0, dy: v.1 });
                sum = (sum.0 + v.0, sum.1 + v.1);
            }
        };
        for v in [(3, 1), (3, -1), (1, 3), (1, -3)] {
            push(v, self.e);
        }
        for v in [(2, 1), (2, -1), (1, 2), (1, -2)] {
            push(v, self.a);
        }
        for v in [(1, 1), (1, -1)] {
            push(v, self.b);
        }
        if self.half == 0 && self.tip == 0 {
            factors.remove(0);
        }
        Decomposition {
            factors,
            shift: (-sum.0 / 2, -sum.1 / 2),
        }
    }
}

/// The exact decomposition of `disk(r)` that every backend uses, or `None` where the table has
/// none (the caller keeps its chord scheme there).
///
/// ```
/// use ibvs::vision::decompose::{disk_decomposition, disk_points};
/// let d = disk_decomposition(10).unwrap();
/// assert_eq!(d.ops_per_pixel(), 20);
/// assert_eq!(d.shift, (-5, 0));
/// assert_eq!(d.points(), disk_points(10));
/// ```
pub fn disk_decomposition(r: u32) -> Option<Decomposition> {
    TABLE
        .get(r as usize)
        .copied()
        .flatten()
        .map(|e| e.decomposition())
}

/// The disk `{(dx, dy): dx^2 + dy^2 <= r^2}`, sorted by `(dy, dx)`.
pub fn disk_points(r: u32) -> Vec<(i32, i32)> {
    let half = super::disk_half_widths(r);
    let ri = r as i32;
    (-ri..=ri)
        .flat_map(|dy| {
            let w = half[(dy + ri) as usize] as i32;
            (-w..=w).map(move |dx| (dx, dy))
        })
        .collect()
}

/// Searches the family of [`TableEntry`] for the cheapest exact decomposition of `disk(r)`
/// (what [`TABLE`] was built from; the tests check the table against it).
pub fn search(r: u32) -> Option<TableEntry> {
    let disk = disk_points(r);
    let ri = r as i64;
    // Extent along x + y of the disk: the diagonal extents must add up too.
    let diag = disk
        .iter()
        .map(|&(x, y)| i64::from(x + y))
        .max()
        .unwrap_or(0);
    let mut best: Option<(u32, TableEntry)> = None;
    for e in 0..=r / 4 {
        for a in 0..=r / 3 {
            for b in 0..=r {
                // Each family adds its half-sum of |dx| to the x extent.
                let ext = i64::from(4 * e + 3 * a + b);
                if ext > ri {
                    break;
                }
                let tip = (ri - ext) as u32;
                let rest = diag - i64::from(6 * e + 4 * a + b);
                for half in 0..=tip {
                    if i64::from((2 * half).max(tip)) != rest {
                        continue;
                    }
                    let cand = TableEntry { half, tip, a, b, e };
                    let d = cand.decomposition();
                    let ops = d.ops_per_pixel();
                    if best.is_some_and(|(o, _)| o <= ops) {
                        continue;
                    }
                    if d.points() == disk {
                        best = Some((ops, cand));
                    }
                }
            }
        }
    }
    best.map(|(_, e)| e)
}

/// Erosion (`erode = true`, neutral 255, min) or dilation (neutral 0, max) of `img` by the
/// element `dec` stands for, with only in-image pixels taking part: the chain of factors on a
/// domain padded by the element's reach, written plainly.
fn chain(img: &GrayImage, dec: &Decomposition, erode: bool) -> GrayImage {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let reach = dec.reach();
    let (pl, pr, pu, pd) = (
        reach.left as usize,
        reach.right as usize,
        reach.up as usize,
        reach.down as usize,
    );
    let (pw, ph) = (w + pl + pr, h + pu + pd);
    let neutral: u8 = if erode { 255 } else { 0 };
    let pick = |a: u8, b: u8| if erode { a.min(b) } else { a.max(b) };
    let mut cur = vec![neutral; pw * ph];
    for y in 0..h {
        cur[(y + pu) * pw + pl..][..w].copy_from_slice(&img.as_raw()[y * w..][..w]);
    }
    // J(p) = min over the element of cur(p + d); outside the padded buffer counts as neutral,
    // which is exact wherever a value is still needed (module docs).
    let at = |buf: &[u8], x: i64, y: i64| -> u8 {
        if x < 0 || y < 0 || x >= pw as i64 || y >= ph as i64 {
            neutral
        } else {
            buf[y as usize * pw + x as usize]
        }
    };
    let apply = |buf: &[u8], offsets: &[(i32, i32)]| -> Vec<u8> {
        let mut out = vec![neutral; pw * ph];
        for y in 0..ph as i64 {
            for x in 0..pw as i64 {
                let mut acc = neutral;
                for &(dx, dy) in offsets {
                    acc = pick(acc, at(buf, x + i64::from(dx), y + i64::from(dy)));
                }
                out[y as usize * pw + x as usize] = acc;
            }
        }
        out
    };
    for f in &dec.factors {
        match *f {
            Factor::SquareTips { half, tip } => {
                let hh = half as i32;
                let row: Vec<(i32, i32)> = (-hh..=hh).map(|d| (d, 0)).collect();
                let col: Vec<(i32, i32)> = (-hh..=hh).map(|d| (0, d)).collect();
                let square = apply(&apply(&cur, &row), &col);
                if tip > half {
                    let t = tip as i32;
                    let tips = apply(&cur, &[(t, 0), (-t, 0), (0, t), (0, -t)]);
                    cur = square
                        .iter()
                        .zip(&tips)
                        .map(|(&a, &b)| pick(a, b))
                        .collect();
                } else {
                    cur = square;
                }
            }
            Factor::Pair { dx, dy } => cur = apply(&cur, &[(0, 0), (dx, dy)]),
        }
    }
    let (sx, sy) = dec.shift;
    let mut out = GrayImage::new(w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            let v = at(
                &cur,
                (x + pl) as i64 + i64::from(sx),
                (y + pu) as i64 + i64::from(sy),
            );
            out.as_mut()[y * w + x] = v;
        }
    }
    out
}

/// Grayscale erosion of `img` by the element `dec` stands for (in-image pixels only): the
/// factor chain on the padded domain. Equal to `vision::erode(img, r)` for
/// `dec = disk_decomposition(r)`.
pub fn erode(img: &GrayImage, dec: &Decomposition) -> GrayImage {
    chain(img, dec, true)
}

/// Grayscale dilation of `img` by the element `dec` stands for (in-image pixels only).
pub fn dilate(img: &GrayImage, dec: &Decomposition) -> GrayImage {
    chain(img, dec, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_entries_sum_to_the_disk_pixel_for_pixel() {
        for r in 0..=MAX_TABLE_RADIUS {
            if let Some(d) = disk_decomposition(r) {
                assert_eq!(d.points(), disk_points(r), "r = {r}");
            }
        }
        assert_eq!(disk_points(10).len(), 317);
    }

    #[test]
    fn radius_10_is_the_20_operation_sum_and_radius_2_is_cheaper_than_two_crosses() {
        let d = disk_decomposition(10).unwrap();
        assert_eq!(d.ops_per_pixel(), 20);
        assert_eq!(d.shift, (-5, 0));
        assert_eq!(d.factors[0], Factor::SquareTips { half: 4, tip: 5 });
        assert_eq!(d.factors.len(), 9);
        let two = Decomposition {
            factors: vec![Factor::SquareTips { half: 0, tip: 1 }; 2],
            shift: (0, 0),
        };
        assert_eq!(two.points(), disk_points(2));
        assert!(disk_decomposition(2).unwrap().ops_per_pixel() <= two.ops_per_pixel());
    }

    #[test]
    fn the_table_is_what_the_search_finds() {
        for r in 0..=MAX_TABLE_RADIUS {
            let found = search(r);
            let table = TABLE[r as usize];
            match (found, table) {
                (None, None) => {}
                (Some(f), Some(t)) => assert_eq!(
                    f.decomposition().ops_per_pixel(),
                    t.decomposition().ops_per_pixel(),
                    "r = {r}: the table is not the cheapest"
                ),
                _ => panic!("r = {r}: table {table:?}, search {found:?}"),
            }
        }
    }

    #[test]
    fn the_chain_equals_the_reference_morphology() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for &(w, h) in &[(1, 1), (37, 23), (5, 40), (64, 3)] {
            let img = GrayImage::from_fn(w, h, |_, _| image::Luma([rng.r#gen::<u8>()]));
            for r in [0, 1, 2, 3, 4, 5, 8, 10, 24] {
                let d = disk_decomposition(r).unwrap();
                assert_eq!(
                    erode(&img, &d),
                    crate::vision::erode(&img, r),
                    "{w}x{h} r={r}"
                );
                assert_eq!(
                    dilate(&img, &d),
                    crate::vision::dilate(&img, r),
                    "{w}x{h} r={r}"
                );
            }
        }
    }
}
