//! `ibvs.FrontEnd`: frames in, threshold, exact moments and the thesis' features out.

use crate::arrays;
use crate::errors::{self, arg_value};
use ibvs::fast::FastExtractor;
use ibvs::gpu::{DEFAULT_BATCH, GpuContext, GpuExtractor};
use ibvs::image::GrayImage;
use ibvs::vision::{FeatureExtractor, FrameResult as RustResult, MAX_ORDER, MAX_RADIUS, Params};
use ibvs::vision::{Polarity, ReferenceExtractor, Stages as RustStages, VisionError};
use ibvs::{RawMoments, ThesisFeatures as RustFeatures};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::sync::{Arc, Mutex};

/// The opened front end. The concrete types (all `Send`) rather than `ibvs::backend::open`'s
/// `Box<dyn FeatureExtractor>`: PyO3 releases the GIL only around `Send` state, and the fast
/// CPU path reads a numpy frame in place through `FastExtractor::extract_pixels`.
pub enum Extractor {
    /// The fast CPU path.
    Cpu(Box<FastExtractor>),
    /// The GPU backend.
    Gpu(Box<GpuExtractor>),
    /// The plain CPU reference.
    Reference(ReferenceExtractor),
}

/// A frame buffer the GPU and reference backends copy a numpy frame into (their interface
/// takes an owned image); reused while the size stays the same.
#[derive(Default)]
pub struct Scratch(Option<GrayImage>);

impl Scratch {
    /// `pixels` as a `width x height` image in the reused buffer.
    pub fn image(&mut self, width: u32, height: u32, pixels: &[u8]) -> &GrayImage {
        match &mut self.0 {
            Some(img) if img.dimensions() == (width, height) => img.copy_from_slice(pixels),
            slot => *slot = GrayImage::from_raw(width, height, pixels.to_vec()),
        }
        self.0.as_ref().expect("the size matches the pixels")
    }
}

impl Extractor {
    /// The extractor as the library's trait object (for the servo and the simulator).
    pub fn as_dyn(&mut self) -> &mut dyn FeatureExtractor {
        match self {
            Extractor::Cpu(e) => e.as_mut(),
            Extractor::Gpu(e) => e.as_mut(),
            Extractor::Reference(e) => e,
        }
    }

    /// One frame given as row-major pixels (read in place on the CPU path).
    pub fn extract_pixels(
        &mut self,
        scratch: &mut Scratch,
        width: u32,
        height: u32,
        pixels: &[u8],
    ) -> Result<RustResult, VisionError> {
        ibvs::vision::check_size(width, height)?;
        match self {
            Extractor::Cpu(e) => e.extract_pixels(width, height, pixels),
            other => other.as_dyn().extract(scratch.image(width, height, pixels)),
        }
    }

    /// The stages of one frame.
    pub fn stages_pixels(
        &mut self,
        scratch: &mut Scratch,
        width: u32,
        height: u32,
        pixels: &[u8],
    ) -> Result<RustStages, VisionError> {
        ibvs::vision::check_size(width, height)?;
        self.as_dyn().stages(scratch.image(width, height, pixels))
    }
}

/// Opens the backend `kind` names: `ibvs::backend::open`'s choice, with its notice.
pub fn open(kind: &str, params: Params, batch: usize) -> PyResult<(Extractor, Option<String>)> {
    let gpu = |ctx: GpuContext| -> Result<(Extractor, Option<String>), ibvs::GpuError> {
        let notice = format!("GPU adapter: {}", ctx.describe());
        let e = GpuExtractor::new(Arc::new(ctx), params, batch)?;
        Ok((Extractor::Gpu(Box::new(e)), Some(notice)))
    };
    let cpu = || Extractor::Cpu(Box::new(FastExtractor::with_params(params)));
    match kind {
        "cpu" => Ok((cpu(), None)),
        "reference" => Ok((Extractor::Reference(ReferenceExtractor { params }), None)),
        "gpu" => {
            let ctx = GpuContext::from_env().map_err(|e| errors::backend(&e))?;
            gpu(ctx).map_err(|e| errors::backend(&e))
        }
        "auto" => Ok(match ibvs::backend::auto_gpu() {
            Err(why) => (cpu(), Some(format!("{why}: using the CPU"))),
            Ok(ctx) => gpu(ctx).unwrap_or_else(|e| {
                (
                    cpu(),
                    Some(format!("the GPU could not be used ({e}): using the CPU")),
                )
            }),
        }),
        other => Err(arg_value(
            "backend",
            format!("{other:?} is not one of \"auto\", \"cpu\", \"gpu\", \"reference\""),
        )),
    }
}

/// Front-end parameters from the Python arguments, each checked and named.
pub fn params(radius: i64, speckle_radius: i64, object: &str) -> PyResult<Params> {
    let radius_of = |arg: &str, v: i64| -> PyResult<u32> {
        if v < 0 || v > i64::from(MAX_RADIUS) {
            return Err(arg_value(
                arg,
                format!("{v} pixels is outside 0..={MAX_RADIUS}"),
            ));
        }
        Ok(v as u32)
    };
    let polarity = match object {
        "dark" => Polarity::Dark,
        "light" => Polarity::Light,
        other => {
            return Err(arg_value(
                "object",
                format!("{other:?} is not \"dark\" or \"light\""),
            ));
        }
    };
    Ok(Params {
        radius: radius_of("radius", radius)?,
        speckle_radius: radius_of("speckle_radius", speckle_radius)?,
        polarity,
    })
}

/// The name of an object polarity.
pub fn polarity_name(p: Polarity) -> &'static str {
    match p {
        Polarity::Dark => "dark",
        Polarity::Light => "light",
    }
}

/// The vision front end: frame -> closing -> gain -> Otsu -> mask -> exact moments.
///
/// `backend`: "auto" (a hardware GPU if there is one, else the fast CPU path), "cpu", "gpu"
/// (an error without an adapter) or "reference" (the plain, slow CPU reference). Every backend
/// gives bit-identical results.
#[pyclass(frozen, module = "ibvs")]
pub struct FrontEnd {
    pub(crate) inner: Mutex<(Extractor, Scratch)>,
    pub(crate) params: Params,
    backend: &'static str,
    notice: Option<String>,
}

impl FrontEnd {
    /// A front end on `kind` with `params`.
    pub fn with_params(kind: &str, params: Params, batch: usize) -> PyResult<FrontEnd> {
        let (extractor, notice) = open(kind, params, batch)?;
        let backend = match extractor {
            Extractor::Cpu(_) => "cpu",
            Extractor::Gpu(_) => "gpu",
            Extractor::Reference(_) => "reference",
        };
        Ok(FrontEnd {
            inner: Mutex::new((extractor, Scratch::default())),
            params,
            backend,
            notice,
        })
    }

    /// Runs `f` on the extractor (the caller has released the GIL).
    pub fn with_extractor_here<T>(&self, f: impl FnOnce(&mut Extractor, &mut Scratch) -> T) -> T {
        let mut guard = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        let (e, s) = &mut *guard;
        f(e, s)
    }

    /// Runs `f` on the extractor with the GIL released.
    pub fn with_extractor<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut Extractor, &mut Scratch) -> T + Send,
    ) -> T {
        py.detach(|| self.with_extractor_here(f))
    }
}

#[pymethods]
impl FrontEnd {
    #[new]
    #[pyo3(signature = (backend = "auto", radius = 10, speckle_radius = 2, object = "dark", batch = DEFAULT_BATCH))]
    fn new(
        backend: &str,
        radius: i64,
        speckle_radius: i64,
        object: &str,
        batch: usize,
    ) -> PyResult<Self> {
        if batch == 0 {
            return Err(arg_value("batch", "0 frames per submission; at least 1"));
        }
        FrontEnd::with_params(backend, params(radius, speckle_radius, object)?, batch)
    }

    /// The backend in use: "cpu", "gpu" or "reference".
    #[getter]
    fn backend(&self) -> &'static str {
        self.backend
    }

    /// What "auto" or "gpu" chose and why (the adapter, or why the CPU is used), or None.
    #[getter]
    fn notice(&self) -> Option<String> {
        self.notice.clone()
    }

    /// The closing radius r (pixels).
    #[getter]
    fn radius(&self) -> u32 {
        self.params.radius
    }

    /// The speckle-removal radius rs (pixels; 0: none).
    #[getter]
    fn speckle_radius(&self) -> u32 {
        self.params.speckle_radius
    }

    /// Which side of the threshold is the object: "dark" or "light".
    #[getter]
    fn object(&self) -> &'static str {
        polarity_name(self.params.polarity)
    }

    /// Threshold and exact moments of one gray frame, a 2-D uint8 array (H, W).
    fn moments(&self, py: Python<'_>, frame: &Bound<'_, PyAny>) -> PyResult<FrameResult> {
        let arr = arrays::frame("frame", frame)?;
        let (w, h, px) = arrays::pixels(&arr)?;
        let r = self.with_extractor(py, |e, s| e.extract_pixels(s, w, h, px));
        r.map(|r| FrameResult::new(r, w, h))
            .map_err(|e| errors::vision(&e))
    }

    /// `moments` of every frame of an (N, H, W) uint8 array; on the GPU one submission per
    /// `batch` frames. A frame that fails raises VisionError naming its index.
    fn moments_batch(
        &self,
        py: Python<'_>,
        frames: &Bound<'_, PyAny>,
    ) -> PyResult<Vec<FrameResult>> {
        let arr = arrays::frames("frames", frames)?;
        let shape = arr.shape().to_vec();
        let (n, h, w) = (shape[0], shape[1] as u32, shape[2] as u32);
        let px = arr
            .as_slice()
            .map_err(|e| arg_value("frames", e.to_string()))?;
        let size = w as usize * h as usize;
        let results = self.with_extractor(py, |e, s| match e {
            Extractor::Cpu(_) | Extractor::Reference(_) => (0..n)
                .map(|i| e.extract_pixels(s, w, h, &px[i * size..(i + 1) * size]))
                .collect::<Vec<_>>(),
            Extractor::Gpu(g) => {
                if let Err(err) = ibvs::vision::check_size(w, h) {
                    return vec![Err(err); n];
                }
                let images: Vec<GrayImage> = (0..n)
                    .map(|i| {
                        GrayImage::from_raw(w, h, px[i * size..(i + 1) * size].to_vec())
                            .expect("the size matches the pixels")
                    })
                    .collect();
                g.extract_batch(&images)
            }
        });
        results
            .into_iter()
            .enumerate()
            .map(|(i, r)| {
                r.map(|r| FrameResult::new(r, w, h)).map_err(|e| {
                    crate::errors::VisionError::new_err(format!(
                        "frames[{i}]: {}",
                        ibvs::error_chain(&e)
                    ))
                })
            })
            .collect()
    }

    /// Every intermediate image of one frame (closed, enhanced, binary, mask) and the
    /// threshold and gain.
    fn stages(&self, py: Python<'_>, frame: &Bound<'_, PyAny>) -> PyResult<Stages> {
        let arr = arrays::frame("frame", frame)?;
        let (w, h, px) = arrays::pixels(&arr)?;
        let s = self.with_extractor(py, |e, sc| e.stages_pixels(sc, w, h, px));
        let s = s.map_err(|e| errors::vision(&e))?;
        let image = |img: GrayImage| -> PyResult<Py<PyAny>> {
            let a = PyArray1::from_vec(py, img.into_raw());
            Ok(a.reshape([h as usize, w as usize])?.into_any().unbind())
        };
        Ok(Stages {
            threshold: s.threshold,
            gain: s.gain.gain(),
            closed: image(s.closed)?,
            enhanced: image(s.enhanced)?,
            binary: image(s.binary)?,
            mask: image(s.mask)?,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "FrontEnd(backend={:?}, radius={}, speckle_radius={}, object={:?})",
            self.backend,
            self.params.radius,
            self.params.speckle_radius,
            self.object()
        )
    }
}

/// The stage images of one frame (numpy uint8 arrays, H x W).
#[pyclass(frozen, get_all, module = "ibvs")]
pub struct Stages {
    /// Otsu's threshold on the enhanced frame.
    threshold: u8,
    /// The gain 255 / mean of eq. 2.7.
    gain: f64,
    /// The closing of the frame by the disk of radius r.
    closed: Py<PyAny>,
    /// The frame after the gain of eq. 2.7.
    enhanced: Py<PyAny>,
    /// Otsu's mask before speckle removal (255 object).
    binary: Py<PyAny>,
    /// The object mask (255 object).
    mask: Py<PyAny>,
}

/// What the front end measured on one frame: threshold and exact raw moments.
#[pyclass(frozen, module = "ibvs")]
pub struct FrameResult {
    result: RustResult,
    width: u32,
    height: u32,
}

impl FrameResult {
    /// The result of a `width x height` frame.
    pub fn new(result: RustResult, width: u32, height: u32) -> Self {
        FrameResult {
            result,
            width,
            height,
        }
    }
}

/// `m[p][q]` for `p + q <= 6` as a triangle of Python ints.
fn triangle<T: Copy>(get: impl Fn(usize, usize) -> T) -> Vec<Vec<T>> {
    (0..=MAX_ORDER)
        .map(|p| (0..=MAX_ORDER - p).map(|q| get(p, q)).collect())
        .collect()
}

#[pymethods]
impl FrameResult {
    /// The exact raw moments: `m[p][q]` (Python ints) for p + q <= 6.
    #[getter]
    fn m(&self) -> Vec<Vec<u128>> {
        triangle(|p, q| self.result.moments.get(p, q))
    }

    /// The central moments `mu[p][q]` (p + q <= 6; floats). VisionError without an object.
    #[getter]
    fn central(&self) -> PyResult<Vec<Vec<f64>>> {
        let mu = self
            .result
            .moments
            .central()
            .map_err(|e| errors::vision(&e))?;
        Ok(triangle(|p, q| mu.get(p, q)))
    }

    /// The centroid (u_g, v_g) in pixels. VisionError without an object.
    #[getter]
    fn centroid(&self) -> PyResult<(f64, f64)> {
        let mu = self
            .result
            .moments
            .central()
            .map_err(|e| errors::vision(&e))?;
        Ok(mu.centroid)
    }

    /// Otsu's threshold on the enhanced frame.
    #[getter]
    fn threshold(&self) -> u8 {
        self.result.threshold
    }

    /// The gain 255 / mean of eq. 2.7.
    #[getter]
    fn gain(&self) -> f64 {
        255.0 * (self.pixels() as f64) / self.result.sum as f64
    }

    /// The sum S of the frame's pixels.
    #[getter]
    fn sum(&self) -> u64 {
        self.result.sum
    }

    /// The number of object pixels (m00).
    #[getter]
    fn object_pixels(&self) -> u64 {
        self.result.moments.area()
    }

    /// The frame's width in pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.width
    }

    /// The frame's height in pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.height
    }

    /// The thesis' six features relative to the principal point (default the image centre
    /// ((W-1)/2, (H-1)/2)). FeatureError when they are undefined.
    #[pyo3(signature = (principal = None))]
    fn features(&self, principal: Option<(f64, f64)>) -> PyResult<ThesisFeatures> {
        let (u0, v0) = principal.unwrap_or((
            (f64::from(self.width) - 1.0) / 2.0,
            (f64::from(self.height) - 1.0) / 2.0,
        ));
        if !(u0.is_finite() && v0.is_finite()) {
            return Err(arg_value(
                "principal",
                format!("({u0}, {v0}) is not a finite point"),
            ));
        }
        features_of(&self.result.moments, u0, v0)
    }

    fn __repr__(&self) -> String {
        format!(
            "FrameResult({}x{}, threshold={}, object_pixels={})",
            self.width,
            self.height,
            self.result.threshold,
            self.result.moments.area()
        )
    }
}

impl FrameResult {
    fn pixels(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height)
    }
}

/// The thesis' features of raw moments.
pub fn features_of(m: &RawMoments, u0: f64, v0: f64) -> PyResult<ThesisFeatures> {
    RustFeatures::from_raw(m, u0, v0)
        .map(|f| ThesisFeatures { f })
        .map_err(|e| errors::feature(&e))
}

/// The thesis' six features `[xg, yg, area, alpha, sx, sy]` (pixels, alpha in radians).
#[pyclass(frozen, module = "ibvs")]
pub struct ThesisFeatures {
    f: RustFeatures,
}

#[pymethods]
impl ThesisFeatures {
    /// The names of the six features, in order.
    #[classattr]
    const NAMES: [&'static str; 6] = ["xg", "yg", "area", "alpha", "sx", "sy"];

    /// Centroid abscissa u_g - u0 (pixels).
    #[getter]
    fn xg(&self) -> f64 {
        self.f.xg
    }
    /// Centroid ordinate v_g - v0 (pixels).
    #[getter]
    fn yg(&self) -> f64 {
        self.f.yg
    }
    /// Area m00 (pixels).
    #[getter]
    fn area(&self) -> f64 {
        self.f.area
    }
    /// Orientation 0.5 atan2(2 mu11, mu20 - mu02) (radians).
    #[getter]
    fn alpha(&self) -> f64 {
        self.f.alpha
    }
    /// sx of eq. 3.6.
    #[getter]
    fn sx(&self) -> f64 {
        self.f.sx
    }
    /// sy of eq. 3.6.
    #[getter]
    fn sy(&self) -> f64 {
        self.f.sy
    }

    /// The six as a numpy array, in the order of NAMES.
    fn to_array<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.f.to_array())
    }

    /// The six as a dict name -> value.
    fn to_dict(&self) -> std::collections::BTreeMap<&'static str, f64> {
        Self::NAMES.into_iter().zip(self.f.to_array()).collect()
    }

    fn __repr__(&self) -> String {
        let f = &self.f;
        format!(
            "ThesisFeatures(xg={}, yg={}, area={}, alpha={}, sx={}, sy={})",
            f.xg, f.yg, f.area, f.alpha, f.sx, f.sy
        )
    }
}
