//! The loop any outside simulator or robot drives: a scenario's servo, fed on stdin, answering on
//! stdout. Each request is a header line `teach|step WIDTH HEIGHT q1,q2,...` (joints in rad)
//! followed by WIDTH x HEIGHT raw 8-bit gray pixels; each answer is one line, `taught`,
//! `move qdot1,qdot2,...` (rad/s) or `stop CAUSE: DETAIL` (then command zero velocity).
//!
//! ```sh
//! cargo run --release --example external_loop -- task1 < requests.bin
//! ```
use ibvs::image::GrayImage;
use ibvs::{Action, FastExtractor, Scenario, Servo};
use std::io::{BufRead, Write};

type Error = Box<dyn std::error::Error>;

/// One request: the header's fields and the frame after it.
fn request(input: &mut impl BufRead) -> Result<Option<(String, GrayImage, Vec<f64>)>, Error> {
    let mut line = String::new();
    if input.read_line(&mut line)? == 0 {
        return Ok(None);
    }
    let f: Vec<&str> = line.split_whitespace().collect();
    let [kind, w, h, q] = f[..] else {
        return Err(format!("header {line:?}: want `teach|step WIDTH HEIGHT q1,q2,...`").into());
    };
    let (w, h): (u32, u32) = (w.parse()?, h.parse()?);
    let q = q
        .split(',')
        .map(str::parse)
        .collect::<Result<Vec<f64>, _>>()?;
    let mut pixels = vec![0u8; (w as usize) * (h as usize)];
    input.read_exact(&mut pixels)?;
    let frame = GrayImage::from_raw(w, h, pixels).ok_or("frame size")?;
    Ok(Some((kind.to_string(), frame, q)))
}

fn main() -> Result<(), Error> {
    let name = std::env::args().nth(1).unwrap_or_else(|| "task1".into());
    let scenario = Scenario::load(&name)?;
    let mut servo = Servo::from_scenario(&scenario)?;
    let mut front = FastExtractor::with_params(scenario.vision);
    let (mut input, mut out) = (std::io::stdin().lock(), std::io::stdout().lock());
    while let Some((kind, frame, q)) = request(&mut input)? {
        let answer = match kind.as_str() {
            "teach" => match servo.teach(&mut front, &frame, &q) {
                Ok(_) => "taught".to_string(),
                Err(e) => format!("stop teach: {}", ibvs::error_chain(&e)),
            },
            "step" => match servo.step(&mut front, &frame, &q).action {
                Action::Move { qdot } => {
                    let v: Vec<String> = qdot.iter().map(|x| format!("{x:.9}")).collect();
                    format!("move {}", v.join(","))
                }
                Action::Stop(s) => format!("stop {:?}: {}", s.cause, s.detail),
            },
            other => format!("stop request: unknown request {other:?}"),
        };
        writeln!(out, "{answer}")?;
        out.flush()?;
    }
    Ok(())
}
