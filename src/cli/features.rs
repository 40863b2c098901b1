//! `ibvs features`: prints the moments and features of an image.

use super::preprocess::FrontEndArgs;
use anyhow::Context;
use ibvs::features::ThesisFeatures;
use ibvs::vision::{self, CentralMoments, MAX_ORDER, RawMoments};
use serde_json::{Map, Value, json};
use std::path::PathBuf;

/// Arguments of `ibvs features`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The input frame, or with `--binary` an object mask.
    pub image: PathBuf,
    /// IMAGE is already an object mask (any nonzero pixel is object): skip the front end.
    #[arg(long)]
    pub binary: bool,
    /// Principal point in pixels (default: the image centre ((W-1)/2, (H-1)/2)).
    #[arg(long, value_name = "U0,V0", value_parser = parse_point)]
    pub principal: Option<(f64, f64)>,
    /// Print one JSON object instead of a short summary.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub front_end: FrontEndArgs,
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
}

/// Runs `ibvs features`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let m = measure(&args)?;
    let out = output(&args, &m)?;
    if args.json {
        println!("{}", Value::Object(out));
    } else {
        print!("{}", summary(&args, &m, &out));
    }
    Ok(())
}

/// Reads IMAGE and runs the front end (or reads the mask with `--binary`).
pub fn measure(args: &Args) -> anyhow::Result<Measurement> {
    let name = args.image.display().to_string();
    let (width, height, threshold, moments) = if args.binary {
        let mask = vision::load_mask(&args.image)?;
        let moments = RawMoments::of_mask(&mask);
        (mask.width(), mask.height(), None, moments)
    } else {
        let frame = vision::load_gray(&args.image)?;
        let mut extractor = args.front_end.open_backend()?;
        let r = extractor.extract(&frame).with_context(|| name.clone())?;
        (frame.width(), frame.height(), Some(r.threshold), r.moments)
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
    features.insert("thesis".into(), thesis_json(&thesis));
    // Further feature sets (and the quantities they need, such as depth) go into `features` here.
    out.insert("features".into(), Value::Object(features));
    Ok(out)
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
    s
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
