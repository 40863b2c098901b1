//! PNG ancillary chunks against the memory budget (docs/limits.md): a colour profile (`iCCP`)
//! or compressed text (`zTXt`, `iTXt`) that inflates far beyond the budget, and stored text or
//! EXIF as large as the file may be, each through `ibvs features`, whose peak memory (from
//! `wait4`) must stay below the budget it was given.
//!
//! A test binary of its own: a child's peak memory counts the memory of the process it was
//! started from, so nothing else may run here, and the files are written in pieces.

mod common;

use common::{crc_update, zlib_zeros};
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

const SAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sample_frame.png");

/// Writes the sample frame as a PNG to `path` with the chunk `kind` right after its header:
/// `head`, then `fill` repeated `count` times, written in pieces.
fn write_png_with_chunk(path: &Path, kind: &[u8; 4], head: &[u8], fill: u8, count: usize) {
    let frame = image::open(SAMPLE).unwrap().to_luma8();
    let mut png = Vec::new();
    frame
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    // After the signature (8 bytes) and IHDR (25 bytes).
    f.write_all(&png[..33]).unwrap();
    f.write_all(&((head.len() + count) as u32).to_be_bytes())
        .unwrap();
    f.write_all(kind).unwrap();
    f.write_all(head).unwrap();
    let mut c = crc_update(crc_update(0xffff_ffff, kind), head);
    let piece = vec![fill; 1 << 16];
    let mut left = count;
    while left > 0 {
        let n = left.min(piece.len());
        f.write_all(&piece[..n]).unwrap();
        c = crc_update(c, &piece[..n]);
        left -= n;
    }
    f.write_all(&(!c).to_be_bytes()).unwrap();
    f.write_all(&png[33..]).unwrap();
    f.flush().unwrap();
}

/// Runs `ibvs args` under `IBVS_MEMORY_BUDGET=budget`: its exit status, stderr and peak
/// resident memory in bytes (`wait4`'s `ru_maxrss`).
fn peak_memory(budget: &str, args: &[&str]) -> (Option<i32>, String, u64) {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    let err_path = dir.path().join("stderr");
    // Waited for by `wait4` below, which `Child::wait` cannot replace (it gives no rusage).
    #[allow(clippy::zombie_processes)]
    let child = Command::new(env!("CARGO_BIN_EXE_ibvs"))
        .args(args)
        .env("IBVS_MEMORY_BUDGET", budget)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: `rusage` is plain data that `wait4` fills in; the child is ours and waited for
    // nowhere else.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let waited = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(waited, pid);
    let status = std::process::ExitStatus::from_raw(status);
    let stderr = std::fs::read_to_string(&err_path).unwrap();
    (status.code(), stderr, usage.ru_maxrss as u64 * 1024)
}

#[test]
fn ancillary_png_chunks_stay_within_the_memory_budget() {
    // Before: an iCCP chunk inflating to 2 GiB took the whole budget and more (1,054,588 KB
    // peak with the default 1 GiB, for a 2.09 MB file); here 0.2 MB inflating to 32 MiB
    // took more than the 32 MiB budget, and stored chunks were held twice.
    let dir = tempfile::tempdir().unwrap();
    let budget = 32u64 << 20;
    let bomb = zlib_zeros(1 + 258 * 130_100);
    let with = |head: &[u8]| [head, &bomb].concat();
    let big = 20 << 20;
    // (chunk, its head, filler byte and count, whether the frame decodes)
    type Case = (&'static [u8; 4], Vec<u8>, u8, usize, bool);
    let cases: [Case; 5] = [
        (b"iCCP", with(b"icc\0\0"), 0, 0, true),
        (b"zTXt", with(b"Comment\0\0"), 0, 0, true),
        (b"iTXt", with(b"Comment\0\x01\0en\0\0"), 0, 0, true),
        (b"tEXt", b"Comment\0".to_vec(), b'x', big, false),
        (b"eXIf", b"MM\0\x2a".to_vec(), b'x', big, false),
    ];
    for (kind, head, fill, count, decodes) in cases {
        let name = String::from_utf8_lossy(kind).into_owned();
        let path = dir.path().join(format!("{name}.png"));
        write_png_with_chunk(&path, kind, &head, fill, count);
        let (code, stderr, peak) = peak_memory(
            "32M",
            &[
                "features",
                path.to_str().unwrap(),
                "--json",
                "--backend",
                "cpu",
            ],
        );
        assert!(
            peak < budget,
            "{name}: peak {peak} bytes, above the budget of {budget}"
        );
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        if decodes {
            assert_eq!(code, Some(0), "{name}: {stderr}");
        } else {
            assert_eq!(code, Some(1), "{name}: {stderr}");
            assert!(
                stderr.contains(
                    "its ancillary chunks (text, EXIF, colour profile) need more than the 786432 bytes"
                ),
                "{name}: {stderr}"
            );
            assert_eq!(stderr.lines().count(), 1, "{stderr}");
        }
    }
}
