//! `ibvs features`: prints the moments and features of an image.

use super::preprocess::{FrontEndArgs, print_notice};
use anyhow::{Context, bail};
use ibvs::features::{
    NormalizedMoments, Plane, TahriFeatures, TahriPair, TahriReference, ThesisFeatures,
};
use ibvs::vision::{self, CentralMoments, MAX_ORDER, RawMoments};
use serde_json::{Map, Value, json};
use std::path::PathBuf;

/// Arguments of `ibvs features`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The input frame, or with `--binary` an object mask.
    pub image: PathBuf,
    /// IMAGE is already an object mask (any nonzero pixel is object): skip the front end (its
    /// options and `--backend` are then unused).
    #[arg(long)]
    pub binary: bool,
    /// Principal point in pixels (default: the image centre ((W-1)/2, (H-1)/2)).
    #[arg(long, value_name = "U0,V0", value_parser = parse_point, allow_hyphen_values = true)]
    pub principal: Option<(f64, f64)>,
    /// Print one JSON object instead of a short summary.
    #[arg(long)]
    pub json: bool,
    /// Focal length in pixels (square pixels): needed for `features.tahri` and the interaction
    /// matrices.
    #[arg(long, value_name = "F", allow_hyphen_values = true)]
    pub focal: Option<f64>,
    /// Depth of a fronto-parallel object in metres (the plane 1/Z = 1/depth).
    #[arg(
        long,
        value_name = "Z",
        conflicts_with = "plane",
        allow_hyphen_values = true
    )]
    pub depth: Option<f64>,
    /// Object plane 1/Z = A x + B y + C in normalized coordinates (x = (u - u0)/F), in 1/m.
    #[arg(long, value_name = "A,B,C", value_parser = parse_plane, allow_hyphen_values = true)]
    pub plane: Option<(f64, f64, f64)>,
    /// Which feature sets get an interaction matrix (and, for tahri, features).
    #[arg(long, value_enum, default_value_t = FeatureSet::All)]
    pub set: FeatureSet,
    /// Reference area a* of the Tahri-Chaumette set, normalized units (pixel area / F^2);
    /// default: the current area.
    #[arg(long, value_name = "A0", allow_hyphen_values = true)]
    pub ref_area: Option<f64>,
    /// Reference depth Z* of the Tahri-Chaumette set in metres (default 1, as ViSP).
    #[arg(
        long,
        value_name = "Z0",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub ref_depth: f64,
    #[command(flatten)]
    pub front_end: FrontEndArgs,
}

/// The feature sets `--set` selects.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeatureSet {
    /// The thesis' `[xg, yg, a, alpha, sx, sy]` (pixels).
    Thesis,
    /// Tahri-Chaumette `[xn, yn, an, alpha, Sx|C4, Sy|C6]` (normalized, as ViSP).
    Tahri,
    /// Both.
    All,
}

impl FeatureSet {
    fn thesis(self) -> bool {
        self != FeatureSet::Tahri
    }
    fn tahri(self) -> bool {
        self != FeatureSet::Thesis
    }
}

/// What the front end measured on one image: everything the features are computed from.
#[derive(Debug, Clone)]
pub struct Measurement {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Otsu's threshold, `None` when the input was a mask (`--binary`).
    pub threshold: Option<u8>,
    /// Exact raw moments of the object mask.
    pub moments: RawMoments,
    /// Central moments (the mask has at least one object pixel).
    pub central: CentralMoments,
    /// Principal point `(u0, v0)` in pixels.
    pub principal: (f64, f64),
    /// The backend's notice, printed once on stderr when the command succeeds.
    pub notice: Option<String>,
}

/// Runs `ibvs features`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let m = measure(&args)?;
    let out = output(&args, &m)?;
    if args.json {
        outln!("{}", Value::Object(out))?;
    } else {
        super::write_stdout(&summary(&args, &m, &out))?;
    }
    print_notice(m.notice.as_deref());
    Ok(())
}

/// Reads IMAGE and runs the front end (or reads the mask with `--binary`).
pub fn measure(args: &Args) -> anyhow::Result<Measurement> {
    let name = args.image.display().to_string();
    let (width, height, threshold, moments, notice) = if args.binary {
        let mask = vision::load_mask(&args.image)?;
        let moments = RawMoments::of_mask(&mask);
        (mask.width(), mask.height(), None, moments, None)
    } else {
        let frame = vision::load_gray(&args.image)?;
        let mut opened = args.front_end.open_backend()?;
        let r = opened
            .extractor
            .extract(&frame)
            .with_context(|| name.clone())?;
        let size = (frame.width(), frame.height());
        (size.0, size.1, Some(r.threshold), r.moments, opened.notice)
    };
    let central = moments.central().with_context(|| name.clone())?;
    let principal = args.principal.unwrap_or((
        (f64::from(width) - 1.0) / 2.0,
        (f64::from(height) - 1.0) / 2.0,
    ));
    Ok(Measurement {
        width,
        height,
        threshold,
        moments,
        central,
        principal,
        notice,
    })
}

/// The whole output as one JSON object: `width`, `height`, `threshold`, `principal`,
/// `moments`, `central` and `features` (one entry per feature set).
pub fn output(args: &Args, m: &Measurement) -> anyhow::Result<Map<String, Value>> {
    let name = args.image.display().to_string();
    let mut out = Map::new();
    out.insert("image".into(), json!(name));
    out.insert("width".into(), json!(m.width));
    out.insert("height".into(), json!(m.height));
    out.insert("threshold".into(), json!(m.threshold));
    out.insert("principal".into(), json!([m.principal.0, m.principal.1]));
    out.insert("moments".into(), Value::Object(moments_json(&m.moments)));
    out.insert("central".into(), Value::Object(central_json(&m.central)));

    let mut features = Map::new();
    let (u0, v0) = m.principal;
    let thesis = ThesisFeatures::from_raw(&m.moments, u0, v0).with_context(|| name.clone())?;
    check_finite(
        "--principal",
        "thesis features",
        &[
            thesis.xg,
            thesis.yg,
            thesis.area,
            thesis.alpha,
            thesis.sx,
            thesis.sy,
        ],
    )?;
    features.insert("thesis".into(), thesis_json(&thesis));
    let camera = camera(args)?;
    let mut interaction = Map::new();
    // Features far from the image centre come from --principal: errors name it as given.
    let principal_given = args
        .principal
        .map(|(u, v)| format!(" (with --principal {},{})", short(u), short(v)))
        .unwrap_or_default();
    if let Some((focal, plane)) = camera {
        let set = args.set;
        let normalized = NormalizedMoments::from_pixels(&m.central, u0, v0, focal)
            .with_context(|| name.clone())?;
        // Every normalized moment divides by a power of F: an extreme focal length makes them
        // 0 or infinite, and that is the focal length's fault, not a later option's.
        let scaled =
            normalized
                .mu
                .iter()
                .flatten()
                .chain([&normalized.m00, &normalized.xg, &normalized.yg]);
        if normalized.m00 <= 0.0 || scaled.into_iter().any(|v| !v.is_finite()) {
            bail!(
                "--focal {}: the normalized moments (pixel moments over powers of F) are 0 or not finite (area {:e} = {} pixels / F^2): the focal length is out of range for this image",
                short(focal),
                normalized.m00,
                m.moments.area()
            );
        }
        if set.tahri() {
            let reference =
                match args.ref_area {
                    Some(area) => TahriReference::new(area, args.ref_depth)
                        .context("--ref-area/--ref-depth")?,
                    None => TahriReference::new(normalized.m00, args.ref_depth)
                        .context("--ref-depth")?,
                };
            let f = TahriFeatures::from_moments(&normalized, &reference)
                .with_context(|| format!("{name}: Tahri-Chaumette features{principal_given}"))?;
            check_finite(
                "--focal/--ref-area/--ref-depth",
                "Tahri-Chaumette features",
                &[f.xn, f.yn, f.an, f.alpha, f.r1, f.r2],
            )?;
            features.insert("tahri".into(), tahri_json(&f, &reference));
            if let Some(plane) = plane {
                let l = TahriFeatures::interaction(&normalized, &reference, &plane).with_context(
                    || format!("{name}: Tahri-Chaumette interaction{principal_given}"),
                )?;
                check_finite(
                    "--focal/--depth/--plane",
                    "Tahri-Chaumette interaction matrix",
                    l.as_slice(),
                )?;
                interaction.insert("tahri".into(), matrix_json(&l));
            }
        }
        if let (true, Some(plane)) = (set.thesis(), plane) {
            let l = ThesisFeatures::interaction_from_raw(&m.moments, u0, v0, focal, &plane)
                .with_context(|| format!("{name}: thesis interaction{principal_given}"))?;
            check_finite(
                "--focal/--depth/--plane",
                "thesis interaction matrix",
                l.as_slice(),
            )?;
            interaction.insert("thesis".into(), matrix_json(&l));
        }
        if let Some(plane) = plane {
            out.insert("focal".into(), json!(focal));
            out.insert("plane".into(), json!([plane.a, plane.b, plane.c]));
        }
    }
    out.insert("features".into(), Value::Object(features));
    if !interaction.is_empty() {
        out.insert("interaction".into(), Value::Object(interaction));
    }
    Ok(out)
}

/// A number as a user would type it: exponent notation when it is huge or tiny.
fn short(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-6..1e15).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// Refuses a result with a non-finite number (JSON would print it as `null`), blaming `cause`.
fn check_finite(cause: &str, what: &str, values: &[f64]) -> anyhow::Result<()> {
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        bail!("{cause}: the {what} are not finite ({v}): the values given are out of range");
    }
    Ok(())
}

/// The focal length and, when a depth or plane is given, the object plane; prints once on
/// stderr why no interaction matrix is computed otherwise.
fn camera(args: &Args) -> anyhow::Result<Option<(f64, Option<Plane>)>> {
    let plane = match (args.depth, args.plane) {
        (Some(z), _) => Some(Plane::fronto_parallel(z).with_context(|| format!("--depth {z}"))?),
        (None, Some((a, b, c))) => {
            Some(Plane::new(a, b, c).with_context(|| format!("--plane {a},{b},{c}"))?)
        }
        (None, None) => None,
    };
    let Some(focal) = args.focal else {
        errln!(
            "note: no interaction matrices (and no Tahri-Chaumette features): they need --focal F and --depth Z or --plane A,B,C"
        );
        return Ok(None);
    };
    if !(focal.is_finite() && focal > 0.0) {
        bail!(
            "--focal {}: the focal length must be a finite number of pixels > 0",
            short(focal)
        );
    }
    if plane.is_none() {
        errln!(
            "note: no interaction matrices: they need --depth Z or --plane A,B,C besides --focal"
        );
    }
    Ok(Some((focal, plane)))
}

/// A matrix as an array of rows.
pub fn matrix_json(l: &nalgebra::Matrix6<f64>) -> Value {
    Value::Array(
        (0..6)
            .map(|r| json!((0..6).map(|c| l[(r, c)]).collect::<Vec<f64>>()))
            .collect(),
    )
}

/// The Tahri-Chaumette features (normalized units) as a JSON object; the last two are
/// `sx, sy` or `c4, c6` after `pair`.
pub fn tahri_json(f: &TahriFeatures, r: &TahriReference) -> Value {
    let (k1, k2, pair) = match f.pair {
        TahriPair::SxSy => ("sx", "sy", "sxsy"),
        TahriPair::C4C6 => ("c4", "c6", "c4c6"),
    };
    let mut map = Map::new();
    map.insert("xn".into(), json!(f.xn));
    map.insert("yn".into(), json!(f.yn));
    map.insert("an".into(), json!(f.an));
    map.insert("alpha".into(), json!(f.alpha));
    map.insert(k1.into(), json!(f.r1));
    map.insert(k2.into(), json!(f.r2));
    map.insert("pair".into(), json!(pair));
    map.insert("ref_area".into(), json!(r.area));
    map.insert("ref_depth".into(), json!(r.depth));
    Value::Object(map)
}

/// Every raw moment `m{p}{q}` with `p + q <= 6` as an exact JSON integer.
pub fn moments_json(m: &RawMoments) -> Map<String, Value> {
    let mut map = Map::new();
    for order in 0..=MAX_ORDER {
        for p in (0..=order).rev() {
            let q = order - p;
            map.insert(format!("m{p}{q}"), Value::from(m.get(p, q)));
        }
    }
    map
}

/// Every central moment `mu{p}{q}` with `2 <= p + q <= 6`.
pub fn central_json(mu: &CentralMoments) -> Map<String, Value> {
    let mut map = Map::new();
    for order in 2..=MAX_ORDER {
        for p in (0..=order).rev() {
            let q = order - p;
            map.insert(format!("mu{p}{q}"), json!(mu.get(p, q)));
        }
    }
    map
}

/// The thesis' six features (pixels, radians) as a JSON object.
pub fn thesis_json(f: &ThesisFeatures) -> Value {
    json!({
        "xg": f.xg,
        "yg": f.yg,
        "area": f.area,
        "alpha": f.alpha,
        "sx": f.sx,
        "sy": f.sy,
    })
}

/// A short human-readable summary of the output.
fn summary(args: &Args, m: &Measurement, out: &Map<String, Value>) -> String {
    let mut s = format!("{}: {}x{}", args.image.display(), m.width, m.height);
    match m.threshold {
        Some(t) => s += &format!(", Otsu threshold {t}"),
        None => s += ", binary mask",
    }
    s += &format!(
        ", {} object pixels, centroid ({:.3}, {:.3})\n",
        m.moments.area(),
        m.central.centroid.0,
        m.central.centroid.1
    );
    s += &format!(
        "principal point ({:.3}, {:.3})\n",
        m.principal.0, m.principal.1
    );
    if let Some(Value::Object(sets)) = out.get("features") {
        for (set, values) in sets {
            if let Value::Object(values) = values {
                let list: Vec<String> = values
                    .iter()
                    .map(|(k, v)| match v.as_f64() {
                        Some(x) => format!("{k} = {x:.6}"),
                        None => format!("{k} = {v}"),
                    })
                    .collect();
                s += &format!("{set}: {}\n", list.join(", "));
            }
        }
    }
    if let Some(Value::Object(sets)) = out.get("interaction") {
        for (set, rows) in sets {
            s += &format!("interaction.{set} (columns vx vy vz wx wy wz):\n");
            for row in rows.as_array().into_iter().flatten() {
                let cells: Vec<String> = row
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|v| format!("{:>13.6e}", v.as_f64().unwrap_or(f64::NAN)))
                    .collect();
                s += &format!("  {}\n", cells.join(" "));
            }
        }
    }
    s
}

/// Parses `A,B,C` (three finite numbers).
fn parse_plane(text: &str) -> Result<(f64, f64, f64), String> {
    let bad = || format!("`{text}` is not A,B,C (three finite numbers separated by commas)");
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut v = [0f64; 3];
    for (k, p) in parts.iter().enumerate() {
        v[k] = p.trim().parse().map_err(|_| bad())?;
        if !v[k].is_finite() {
            return Err(bad());
        }
    }
    Ok((v[0], v[1], v[2]))
}

/// Parses `U0,V0` (two finite numbers).
fn parse_point(text: &str) -> Result<(f64, f64), String> {
    let bad = || format!("`{text}` is not U0,V0 (two finite numbers separated by a comma)");
    let (a, b) = text.split_once(',').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    if !a.is_finite() || !b.is_finite() {
        return Err(bad());
    }
    Ok((a, b))
}
