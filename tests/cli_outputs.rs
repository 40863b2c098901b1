//! Output folders of the binary under races, kills and occupied destinations (the rules of
//! `ibvs::outdir`, `docs/outputs.md`), and its messages: write errors on stdout, OS messages
//! said once, control characters escaped.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn ibvs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ibvs"))
}

fn run_ibvs(args: &[&str]) -> Output {
    ibvs().args(args).output().expect("the ibvs binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().expect("temporary paths are UTF-8")
}

/// A run that lasts a second or more (the reference front end, a fixed number of iterations),
/// so that a competitor can act while it writes. It stops at the cap: exit 1 even when it
/// published.
fn slow_run(out: &Path) -> Child {
    slow_run_with(out, &[])
}

/// [`slow_run`] with `extra` arguments.
fn slow_run_with(out: &Path, extra: &[&str]) -> Child {
    ibvs()
        .args([
            "run",
            "task1",
            "--backend",
            "reference",
            "--max-iterations",
            "12",
            "--no-animation",
            "--out",
            s(out),
        ])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("ibvs starts")
}

/// A quick run (3 iterations on the fast CPU path).
fn quick_run(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        "task1",
        "--backend",
        "cpu",
        "--max-iterations",
        "3",
        "--no-animation",
        "--out",
        s(out),
    ];
    args.extend(extra);
    run_ibvs(&args)
}

/// The hidden entries of `dir` (temporary folders).
fn hidden(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    v.sort();
    v
}

/// Waits until `dir` holds at least `n` hidden entries (the temporary folders of running
/// writers); panics if `child` ends first or nothing appears within a minute.
fn wait_for_temporaries(dir: &Path, n: usize, child: &mut Child) -> Vec<PathBuf> {
    let start = Instant::now();
    loop {
        let found = hidden(dir);
        if found.len() >= n {
            return found;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("ibvs ended ({status}) before {n} temporary folder(s) appeared in {dir:?}");
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no temporary folder appeared"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn two_writers_to_one_out_exactly_one_publishes() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    let mut a = slow_run(&out);
    let mut b = slow_run(&out);
    // Both check `out` (absent) at their start and write for a second or more: seeing both
    // temporary folders at once shows that both are past the check, so the race is on.
    let start = Instant::now();
    let both_writing = loop {
        if hidden(root.path()).len() >= 2 {
            break true;
        }
        let ended = a.try_wait().unwrap().is_some() && b.try_wait().unwrap().is_some();
        if ended || start.elapsed() > Duration::from_secs(60) {
            break false;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let published: Vec<&Output> = [&a, &b]
        .into_iter()
        .filter(|o| text(&o.stdout).contains("outputs written to"))
        .collect();
    assert_eq!(
        published.len(),
        1,
        "exactly one says it wrote the outputs:\nA: {}{}\nB: {}{}",
        text(&a.stdout),
        text(&a.stderr),
        text(&b.stdout),
        text(&b.stderr)
    );
    let loser = if published[0].stdout == a.stdout {
        &b
    } else {
        &a
    };
    let err = text(&loser.stderr);
    assert!(!loser.status.success());
    assert!(
        err.contains("appeared or changed while the output was being written"),
        "{err}"
    );
    assert!(err.contains("the finished output is in"), "{err}");
    assert!(out.join(".ibvs-output").is_file());
    assert!(out.join("summary.json").is_file());
    assert!(hidden(root.path()).is_empty(), "no temporary folder left");
    assert!(
        both_writing,
        "the two runs were not writing at the same time"
    );
}

#[test]
fn of_two_overwriters_the_later_refuses_and_keeps_the_first_output() {
    // Before: A (slow) and B (quick) both replaced the same previous output; B finished first
    // and said so, then A swapped B's output out and deleted it, and said so too.
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    quick_run(&out, &[]);
    assert!(out.join(".ibvs-output").is_file());
    let mut a = slow_run_with(&out, &["--overwrite"]);
    wait_for_temporaries(root.path(), 1, &mut a);
    let b = quick_run(&out, &["--overwrite"]);
    assert!(
        text(&b.stdout).contains("outputs written to"),
        "{}",
        text(&b.stderr)
    );
    let b_marker = std::fs::read_to_string(out.join(".ibvs-output")).unwrap();
    let a = a.wait_with_output().unwrap();
    let err = text(&a.stderr);
    assert!(
        !text(&a.stdout).contains("outputs written to"),
        "A finished after B and must not publish: {err}"
    );
    assert!(
        err.contains("appeared or changed while the output was being written"),
        "{err}"
    );
    assert!(err.contains("the finished output is in"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join(".ibvs-output")).unwrap(),
        b_marker,
        "B's output is still in place"
    );
    assert!(out.join("summary.json").is_file());
    let kept: Vec<String> = names(root.path())
        .into_iter()
        .filter(|n| n.starts_with("out.unpublished-"))
        .collect();
    assert_eq!(
        kept.len(),
        1,
        "A's output is kept: {:?}",
        names(root.path())
    );
    assert!(root.path().join(&kept[0]).join("summary.json").is_file());
    assert!(hidden(root.path()).is_empty(), "no temporary folder left");
}

#[test]
fn a_fifo_as_the_marker_of_out_is_refused_at_once() {
    // Before: `run task1 --out D` hung in the destination check (more than 65 s).
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let made = Command::new("mkfifo")
        .arg(out.join(".ibvs-output"))
        .status()
        .unwrap();
    assert!(made.success());
    let sample = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sample_frame.png");
    for args in [
        vec!["run", "task1", "--out", s(&out)],
        vec!["preprocess", sample, "--out", s(&out), "--overwrite"],
    ] {
        let start = Instant::now();
        let mut child = ibvs()
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if start.elapsed() > Duration::from_secs(10) {
                child.kill().unwrap();
                panic!("{args:?} still runs after 10 s");
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let err = text(&child.wait_with_output().unwrap().stderr);
        assert_eq!(status.code(), Some(1), "{err}");
        assert!(
            err.contains("its .ibvs-output is a FIFO (named pipe), not a file"),
            "{err}"
        );
    }
}

#[test]
fn an_out_name_of_255_bytes_is_written() {
    // Before: "File name too long" from the temporary name (the name plus 23 bytes).
    let root = tempfile::tempdir().unwrap();
    for len in [233, 255] {
        let out = root.path().join("o".repeat(len));
        let r = quick_run(&out, &[]);
        assert!(
            text(&r.stdout).contains("outputs written to"),
            "{len}: {}",
            text(&r.stderr)
        );
        assert!(out.join("summary.json").is_file());
    }
}

#[test]
fn an_out_ending_in_a_dot_is_the_folder_itself() {
    // Before: `--out X/sd/.` passed the check, ran, then failed "moving the output into place".
    let root = tempfile::tempdir().unwrap();
    let given = format!("{}/sd/.", s(root.path()));
    let r = quick_run(Path::new(&given), &[]);
    assert!(
        text(&r.stdout).contains("outputs written to"),
        "{}",
        text(&r.stderr)
    );
    assert!(root.path().join("sd/summary.json").is_file());
}

#[test]
fn a_file_appearing_in_out_during_a_run_survives_and_the_run_is_refused() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    let mut a = slow_run(&out);
    wait_for_temporaries(root.path(), 1, &mut a);
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("mine.txt"), "mine").unwrap();
    let a = a.wait_with_output().unwrap();
    let err = text(&a.stderr);
    assert_eq!(names(&out), ["mine.txt"], "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("mine.txt")).unwrap(),
        "mine"
    );
    assert!(!a.status.success());
    assert!(
        !text(&a.stdout).contains("outputs written"),
        "{}",
        text(&a.stdout)
    );
    assert!(err.contains("appeared or changed"), "{err}");
    assert!(hidden(root.path()).is_empty(), "no temporary folder left");
}

#[test]
fn a_run_killed_while_writing_leaves_no_out_and_the_next_run_removes_its_folder() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    let mut a = slow_run(&out);
    let temporaries = wait_for_temporaries(root.path(), 1, &mut a);
    a.kill().unwrap(); // SIGKILL
    a.wait().unwrap();
    assert!(!out.exists(), "no partial output");
    assert_eq!(
        hidden(root.path()),
        temporaries,
        "the killed run's folder stays"
    );

    let b = quick_run(&out, &[]);
    let err = text(&b.stderr);
    assert!(hidden(root.path()).is_empty(), "{:?}", hidden(root.path()));
    assert!(text(&b.stdout).contains("outputs written to"));
    assert!(out.join("summary.json").is_file());
    let name = temporaries[0].file_name().unwrap().to_string_lossy();
    assert!(name.starts_with(".out.ibvs-tmp-"), "{name}");
    assert!(err.contains("note: removed"), "{err}");
    assert!(err.contains(&*name), "{err}");
}

#[test]
fn an_occupied_out_is_refused_before_simulating() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("mine.txt"), "mine").unwrap();
    // About ten seconds of simulation with the reference front end if it were started.
    let start = Instant::now();
    let o = run_ibvs(&["run", "task1", "--backend", "reference", "--out", s(&out)]);
    let took = start.elapsed();
    assert!(took < Duration::from_secs(3), "refused after {took:?}");
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("is a folder that is not empty"));
    assert_eq!(names(&out), ["mine.txt"]);
}

#[test]
fn overwrite_replaces_only_a_previous_output_of_the_same_command() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("out");
    // A folder that looks like a run (it has a summary.json) but is not one.
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("summary.json"), "{}").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let o = quick_run(&out, &["--overwrite"]);
    let err = text(&o.stderr);
    assert_eq!(names(&out), ["notes.txt", "summary.json"], "{err}");
    assert!(!o.status.success());
    assert!(err.contains("is not an output of `ibvs run`"), "{err}");
    assert!(err.contains("left alone"), "{err}");

    // A previous run: refused without --overwrite, replaced with it.
    let run = root.path().join("run");
    assert!(text(&quick_run(&run, &[]).stdout).contains("outputs written"));
    let again = quick_run(&run, &[]);
    assert!(
        text(&again.stderr)
            .contains("holds a previous output of `run`; it was left alone (pass --overwrite"),
        "{}",
        text(&again.stderr)
    );
    let before = std::fs::metadata(run.join("summary.json"))
        .unwrap()
        .modified()
        .unwrap();
    let replaced = quick_run(&run, &["--overwrite"]);
    assert!(text(&replaced.stdout).contains("outputs written"));
    assert!(
        std::fs::metadata(run.join("summary.json"))
            .unwrap()
            .modified()
            .unwrap()
            >= before
    );

    // Another command's --overwrite does not take a run's folder, and a run with a file added
    // by hand is no longer a previous output.
    let o = run_ibvs(&["sensitivity", "--overwrite", "--out", s(&run)]);
    assert!(text(&o.stderr).contains("is an output of `ibvs run`, not of `ibvs sensitivity`"));
    std::fs::write(run.join("notes.txt"), "mine").unwrap();
    let o = quick_run(&run, &["--overwrite"]);
    assert!(text(&o.stderr).contains("did not write (such as notes.txt)"));
    assert_eq!(
        std::fs::read_to_string(run.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(hidden(root.path()).is_empty());
}

#[test]
fn a_plain_file_as_out_has_its_own_message_and_is_never_replaced() {
    let root = tempfile::tempdir().unwrap();
    let file = root.path().join("file");
    std::fs::write(&file, "mine").unwrap();
    let f = s(&file);
    let commands: [Vec<&str>; 5] = [
        vec!["run", "task1", "--max-iterations", "3"],
        vec!["preprocess", "no-such-image.png"],
        vec!["compare", "occlusion"],
        vec!["sensitivity"],
        vec!["study", "--trials", "1", "--seed", "1"],
    ];
    for args in &commands {
        for overwrite in [false, true] {
            let mut all = args.clone();
            all.extend(["--out", f]);
            if overwrite {
                all.push("--overwrite");
            }
            let o = run_ibvs(&all);
            let err = text(&o.stderr);
            assert!(!o.status.success(), "{all:?}");
            assert!(
                err.contains(&format!("{f} is a file, not a folder")),
                "{all:?}: {err}"
            );
            assert!(!err.contains("--overwrite"), "{all:?}: {err}");
            assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
        }
    }
    assert_eq!(names(root.path()), ["file"]);
}

#[test]
fn preprocess_never_replaces_files_it_did_not_write() {
    let root = tempfile::tempdir().unwrap();
    let image = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sample_frame.png");
    let out = root.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("mask.png"), "old").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    for extra in [None, Some("--overwrite")] {
        let mut args = vec!["preprocess", image, "--backend", "cpu", "--out", s(&out)];
        args.extend(extra);
        let o = run_ibvs(&args);
        assert!(!o.status.success(), "{args:?}");
        assert!(
            text(&o.stderr).contains("left alone"),
            "{}",
            text(&o.stderr)
        );
        assert_eq!(
            std::fs::read_to_string(out.join("mask.png")).unwrap(),
            "old"
        );
        assert_eq!(
            std::fs::read_to_string(out.join("notes.txt")).unwrap(),
            "mine"
        );
    }
    // Its own previous output is replaced with --overwrite only.
    let stages = root.path().join("stages");
    let args = ["preprocess", image, "--backend", "cpu", "--out", s(&stages)];
    assert!(run_ibvs(&args).status.success());
    let again = run_ibvs(&args);
    assert!(text(&again.stderr).contains("pass --overwrite"));
    let mut with = args.to_vec();
    with.push("--overwrite");
    assert!(run_ibvs(&with).status.success());
    assert_eq!(
        names(&stages),
        [
            ".ibvs-output",
            "binary.png",
            "closed.png",
            "enhanced.png",
            "mask.png"
        ]
    );
    assert_eq!(names(root.path()), ["out", "stages"]);
}

#[test]
fn write_errors_on_stdout_are_errors() {
    // A reader that closed the pipe before the first line.
    let mut child = ibvs()
        .args([
            "stream",
            "--width",
            "8",
            "--height",
            "8",
            "--backend",
            "cpu",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || while stdin.write_all(&[0u8; 64]).is_ok() {});
    let o = child.wait_with_output().unwrap();
    writer.join().unwrap();
    let err = text(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("stdout was closed by its reader"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");

    // A full disk, for each command that prints to stdout.
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");
    let frame = format!("{data}/sample_frame.png");
    let urdf = format!("{data}/tilted_arm.urdf");
    let commands: [&[&str]; 6] = [
        &["scenarios"],
        &["scenario", "show", "task1"],
        &["scenario", "check", "task1"],
        &["features", &frame, "--backend", "cpu"],
        &["features", &frame, "--backend", "cpu", "--json"],
        &["robot", "info", "--urdf", &urdf],
    ];
    let Ok(_) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        eprintln!("SKIPPED the full-disk cases: no /dev/full");
        return;
    };
    for args in commands {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let o = ibvs().args(args).stdout(full).output().unwrap();
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        let last = err.lines().last().unwrap_or_default();
        assert!(last.starts_with("error: writing stdout"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// A stderr that cannot be written (`2>/dev/full`) does not turn an error into a panic: the
/// exit status still says what happened.
#[test]
fn a_full_stderr_keeps_the_exit_status() {
    let Ok(_) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        eprintln!("SKIPPED: no /dev/full");
        return;
    };
    let root = tempfile::tempdir().unwrap();
    let missing = root.path().join("missing.toml");
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = ibvs()
        .args(["run", s(&missing), "--out", s(&root.path().join("o"))])
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn os_messages_are_said_once_and_control_characters_escaped() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("folder.toml");
    std::fs::create_dir(&dir).unwrap();
    let o = run_ibvs(&["run", s(&dir), "--out", s(&root.path().join("o"))]);
    let err = text(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("cannot read scenario file"), "{err}");
    // A folder is refused by its kind before it is read (EISDIR was said twice once).
    assert_eq!(
        err.matches("is a folder, not a regular file").count(),
        1,
        "{err}"
    );

    let task1 = text(&run_ibvs(&["scenario", "show", "task1"]).stdout);
    let evil = task1.replacen(
        "name = \"task1\"",
        "name = \"evil\\u001b[31mred\\u0007\\nnext\"",
        1,
    );
    assert_ne!(evil, task1);
    let file = root.path().join("evil.toml");
    std::fs::write(&file, evil).unwrap();
    let o = run_ibvs(&[
        "run",
        s(&file),
        "--backend",
        "cpu",
        "--max-iterations",
        "2",
        "--no-animation",
        "--out",
        s(&root.path().join("evil2")),
    ]);
    let (out, err) = (text(&o.stdout), text(&o.stderr));
    for t in [&out, &err] {
        assert!(!t.contains('\u{1b}') && !t.contains('\u{7}'), "{t:?}");
    }
    assert!(
        out.starts_with("evil\\u{1b}[31mred\\u{7}\\nnext: stopped"),
        "{out}"
    );
    assert_eq!(err.lines().count(), 1, "one line: {err:?}");
    assert!(
        err.contains("evil\\u{1b}[31mred\\u{7}\\nnext did not converge"),
        "{err}"
    );
}
