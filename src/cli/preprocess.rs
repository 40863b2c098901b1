//! `ibvs preprocess`: runs the front end on an image and writes every stage image.

use anyhow::Context;
use ibvs::backend::{self, BackendKind};
use ibvs::outdir::Staging;
use ibvs::vision::{self, Params, Polarity, Stages};
use image::GrayImage;
use serde_json::{Map, Value, json};
use std::path::{Path, PathBuf};

/// Options of the front end shared by `ibvs preprocess` and `ibvs features` (thesis ch. 2).
#[derive(clap::Args, Debug, Clone)]
pub struct FrontEndArgs {
    /// Radius r of the closing disk (step 2); 0 disables the closing.
    #[arg(long, value_name = "R", default_value_t = 10)]
    pub radius: u32,
    /// Radius rs of the speckle-removal disk (step 4); 0 disables it.
    #[arg(long, value_name = "RS", default_value_t = 2)]
    pub speckle_radius: u32,
    /// Which side of Otsu's threshold is the object.
    #[arg(long, value_enum, default_value_t = Polarity::Dark)]
    pub object: Polarity,
    /// Which implementation processes the frame.
    #[arg(long, value_enum, default_value_t = BackendKind::Auto)]
    pub backend: BackendKind,
}

impl FrontEndArgs {
    /// The library parameters these options stand for.
    pub fn params(&self) -> Params {
        Params {
            radius: self.radius,
            speckle_radius: self.speckle_radius,
            polarity: self.object,
        }
    }

    /// Opens the chosen backend. Its notice (e.g. a CPU fallback) is for [`print_notice`] once
    /// the command has succeeded, so that a failure stays a single error line.
    pub fn open_backend(&self) -> anyhow::Result<backend::Opened> {
        Ok(backend::open(self.backend, self.params())?)
    }
}

/// Prints a backend's notice, if any, once on stderr.
pub fn print_notice(notice: Option<&str>) {
    if let Some(notice) = notice {
        errln!("note: {notice}");
    }
}

/// Arguments of `ibvs preprocess`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The input frame (PNG, PGM/PPM, BMP, JPEG, TIFF; colour is converted to luma).
    pub image: PathBuf,
    /// Folder for closed.png, enhanced.png, binary.png and mask.png (255 = object), written
    /// whole at the end. It must not exist, or be empty.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replaces the output folder of a previous `ibvs preprocess` (nothing else).
    #[arg(long)]
    pub overwrite: bool,
    #[command(flatten)]
    pub front_end: FrontEndArgs,
}

/// The stage images, in the order the front end produces them, with their file names.
const STAGE_FILES: [&str; 4] = ["closed.png", "enhanced.png", "binary.png", "mask.png"];

/// Runs `ibvs preprocess`: `--out` is checked first, everything is computed before anything
/// is written, and the folder appears only once all the images are in it.
pub fn run(args: Args) -> anyhow::Result<()> {
    let staging = Staging::prepare(&args.out, "preprocess", args.overwrite)?;
    super::report_removed_stale(staging.removed_stale());
    let frame = vision::load_gray(&args.image)?;
    let mut opened = args.front_end.open_backend()?;
    let stages = opened
        .extractor
        .stages(&frame)
        .with_context(|| args.image.display().to_string())?;
    let images: [&GrayImage; 4] = [
        &stages.closed,
        &stages.enhanced,
        &stages.binary,
        &stages.mask,
    ];
    for (name, img) in STAGE_FILES.iter().zip(images) {
        let path = staging.dir().join(name);
        img.save_with_format(&path, image::ImageFormat::Png)
            .with_context(|| format!("writing {name} for {}", args.out.display()))?;
    }
    let out = staging.publish()?;
    let mut report = stage_summary(&args.image, &frame, &stages, opened.extractor.name());
    report.insert("out".into(), json!(out.display().to_string()));
    outln!("{}", Value::Object(report))?;
    print_notice(opened.notice.as_deref());
    Ok(())
}

/// The numbers of a pre-processed frame: `mean`, `gain`, `threshold`, `object_pixels` and more.
pub fn stage_summary(
    image: &Path,
    frame: &GrayImage,
    stages: &Stages,
    backend: &str,
) -> Map<String, Value> {
    let count = |m: &GrayImage| m.iter().filter(|&&p| p != 0).count();
    let mut map = Map::new();
    map.insert("image".into(), json!(image.display().to_string()));
    map.insert("backend".into(), json!(backend));
    map.insert("width".into(), json!(frame.width()));
    map.insert("height".into(), json!(frame.height()));
    map.insert("sum".into(), json!(stages.gain.sum));
    map.insert("mean".into(), json!(stages.gain.mean()));
    map.insert("gain".into(), json!(stages.gain.gain()));
    map.insert("threshold".into(), json!(stages.threshold));
    map.insert("binary_pixels".into(), json!(count(&stages.binary)));
    map.insert("object_pixels".into(), json!(count(&stages.mask)));
    map
}
