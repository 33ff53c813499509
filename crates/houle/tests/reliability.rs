//! Interruptions and failures of `houle run`, end to end: checkpoints and
//! `houle resume` (bit-identical to an uninterrupted run, with 1 or 2
//! threads), SIGKILL (every file on disk complete, at most one checkpoint
//! interval lost), Ctrl-C (a checkpoint, exit code 130), an unstable run
//! (exit code 3, the last good state written), and the input errors of
//! the new options.

use houle_io::{Checkpoint, CsvTable};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn houle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_houle"))
        .args(args)
        .output()
        .expect("run houle")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("houle-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The small dam break every test runs: 200 particles.
const SCENE: [&str; 4] = ["dam-break", "--set", "domain.dx=0.1", "--quiet"];

fn run(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run"];
    args.extend(SCENE);
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(extra);
    houle(&args)
}

fn spawn(out: &Path, extra: &[&str]) -> Child {
    let mut args = vec!["run"];
    args.extend(SCENE);
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(extra);
    Command::new(env!("CARGO_BIN_EXE_houle"))
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn houle")
}

/// Wait (polling, at most two minutes) until `cond` holds.
fn wait_for(what: &str, mut cond: impl FnMut() -> bool) {
    let start = Instant::now();
    while !cond() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "gave up waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn checkpoint(dir: &Path) -> Checkpoint {
    Checkpoint::read(&dir.join("checkpoint.bin")).unwrap_or_else(|e| panic!("{e}"))
}

fn time_of(c: &Checkpoint) -> f64 {
    c.f64("run").unwrap()[0]
}

/// The particle state of a checkpoint, bit for bit.
fn state_bits(c: &Checkpoint) -> Vec<(String, Vec<u64>)> {
    let mut v = Vec::new();
    for name in c.names().filter(|n| n.starts_with("fluid.")) {
        let bits = match c.get(name).unwrap() {
            houle_io::Section::F64(x) => x.iter().map(|x| x.to_bits()).collect(),
            houle_io::Section::U32(x) => x.iter().map(|&x| x as u64).collect(),
            other => panic!("{name}: {other:?}"),
        };
        v.push((name.to_string(), bits));
    }
    let run = c.f64("run").unwrap();
    v.push(("time, dt".into(), vec![run[0].to_bits(), run[1].to_bits()]));
    let k = c.u64("counters").unwrap();
    v.push(("steps, outflow, clamps".into(), k[..3].to_vec()));
    v.push((
        "model".into(),
        c.f64("model")
            .unwrap()
            .iter()
            .map(|x| x.to_bits())
            .collect(),
    ));
    v
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Same final particles (every array, bit for bit), probe table and
/// ParaView series, and the same last particle output file.
fn assert_same_run(a: &Path, b: &Path) {
    let (ca, cb) = (checkpoint(a), checkpoint(b));
    let (sa, sb) = (state_bits(&ca), state_bits(&cb));
    for ((na, xa), (_, xb)) in sa.iter().zip(&sb) {
        assert!(
            xa == xb,
            "{na} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
    assert_eq!(sa.len(), sb.len());
    assert_eq!(read(&a.join("probes.csv")), read(&b.join("probes.csv")));
    let pvd = read(&a.join("particles.pvd"));
    assert_eq!(pvd, read(&b.join("particles.pvd")));
    let last = pvd
        .lines()
        .filter_map(|l| l.split("file=\"").nth(1))
        .filter_map(|l| l.split('"').next())
        .next_back()
        .expect("a frame")
        .to_string();
    assert_eq!(
        std::fs::read(a.join(&last)).unwrap(),
        std::fs::read(b.join(&last)).unwrap(),
        "{last}"
    );
}

/// Run A goes to 0.2 s uninterrupted (2 threads); run B goes to 0.1 s
/// with checkpoints (1 thread) and is resumed to 0.2 s (2 threads); run C
/// goes to 0.2 s with 1 thread. All three end bit-identical.
#[test]
fn resume_and_thread_count_give_bit_identical_results() {
    let (a, b, c) = (tmp("a"), tmp("b"), tmp("c"));
    ok(&run(
        &a,
        &[
            "--t-end",
            "0.2",
            "--threads",
            "2",
            "--checkpoint-every",
            "1000",
        ],
    ));
    ok(&run(
        &b,
        &[
            "--t-end",
            "0.1",
            "--threads",
            "1",
            "--checkpoint-every",
            "0.05",
        ],
    ));
    assert!((time_of(&checkpoint(&b)) - 0.1).abs() < 1e-9);
    ok(&houle(&[
        "resume",
        b.to_str().unwrap(),
        "--t-end",
        "0.2",
        "--threads",
        "2",
        "--quiet",
    ]));
    ok(&run(
        &c,
        &[
            "--t-end",
            "0.2",
            "--threads",
            "1",
            "--checkpoint-every",
            "1000",
        ],
    ));
    assert!((time_of(&checkpoint(&a)) - 0.2).abs() < 1e-9);
    assert_same_run(&a, &b);
    assert_same_run(&a, &c);
    let json: serde_json::Value = serde_json::from_str(&read(&b.join("run.json"))).unwrap();
    assert_eq!(json["status"], "completed");
    // resuming a finished run changes nothing
    ok(&houle(&["resume", b.to_str().unwrap(), "--quiet"]));
    assert_same_run(&a, &b);
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A checkpoint of the earlier layout, which held the initial positions
/// (`fluid.x0`) where it now holds the initial heights (`fluid.y0`, the
/// dye), resumes to the same end as an uninterrupted run, dye included.
#[test]
fn a_checkpoint_with_initial_positions_resumes() {
    let (a, b) = (tmp("x0a"), tmp("x0b"));
    ok(&run(&a, &["--t-end", "0.2", "--checkpoint-every", "1000"]));
    ok(&run(&b, &["--t-end", "0.1", "--checkpoint-every", "0.05"]));
    let c = checkpoint(&b);
    let (x, y0) = (c.f64("fluid.x").unwrap(), c.f64("fluid.y0").unwrap());
    let mut old = Checkpoint::new(c.meta.clone());
    for name in c.names() {
        if name == "fluid.y0" {
            // (any x: only the height is read)
            let x0 = y0.iter().zip(x.chunks(2)).flat_map(|(&y, p)| [p[0], y]);
            old.push("fluid.x0", houle_io::Section::F64(x0.collect()));
        } else {
            old.push(name, c.get(name).unwrap().clone());
        }
    }
    old.write(&b.join("checkpoint.bin")).unwrap();
    ok(&houle(&[
        "resume",
        b.to_str().unwrap(),
        "--t-end",
        "0.2",
        "--quiet",
    ]));
    assert_same_run(&a, &b);
    for d in [a, b] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Every file of a run directory is complete: each `.vtp` and `.pvd` is a
/// closed VTK document (and the `.pvd` lists existing files), `probes.csv`
/// and `run.json` parse, the checkpoint passes its checksum. Temporary
/// files of interrupted atomic writes (`.NAME.tmp-…`) are not outputs.
fn assert_files_complete(dir: &Path) {
    let mut seen = 0;
    for d in [dir.to_path_buf(), dir.join("frames")] {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if name.starts_with('.') && name.contains(".tmp-") {
                continue;
            }
            seen += 1;
            let ext = p.extension().map(|x| x.to_string_lossy().to_string());
            match ext.as_deref() {
                Some("vtp") => {
                    let t = read(&p);
                    assert!(t.trim_end().ends_with("</VTKFile>"), "{name} truncated");
                    assert!(t.contains("NumberOfPoints"), "{name}");
                }
                Some("pvd") => {
                    let t = read(&p);
                    assert!(t.trim_end().ends_with("</VTKFile>"), "{name} truncated");
                    for f in t.lines().filter_map(|l| l.split("file=\"").nth(1)) {
                        let f = f.split('"').next().unwrap();
                        assert!(dir.join(f).exists(), "{name} lists missing {f}");
                    }
                }
                Some("csv") => {
                    CsvTable::parse(&read(&p)).unwrap_or_else(|e| panic!("{name}: {e}"));
                }
                Some("json") => {
                    serde_json::from_str::<serde_json::Value>(&read(&p))
                        .unwrap_or_else(|e| panic!("{name}: {e}"));
                }
                Some("bin") => {
                    Checkpoint::read(&p).unwrap_or_else(|e| panic!("{e}"));
                }
                _ => panic!("unexpected file {name}"),
            }
        }
    }
    assert!(seen >= 5, "only {seen} files in {}", dir.display());
}

/// The last time listed in `particles.pvd`.
fn last_output_time(dir: &Path) -> f64 {
    read(&dir.join("particles.pvd"))
        .lines()
        .filter_map(|l| l.split("timestep=\"").nth(1))
        .filter_map(|l| l.split('"').next())
        .map(|t| t.parse::<f64>().unwrap())
        .fold(0.0, f64::max)
}

/// SIGKILL a long run once its first checkpoint is on disk: every file is
/// complete, the checkpoint is at most one interval (plus one output)
/// behind the last output, and resuming it gives the same result as an
/// uninterrupted run.
#[test]
fn sigkill_leaves_complete_files_and_resume_recovers() {
    let (k, u) = (tmp("kill"), tmp("kill-ref"));
    let every = 0.1;
    let mut child = spawn(&k, &["--t-end", "100", "--checkpoint-every", "0.1"]);
    wait_for("the first checkpoint", || k.join("checkpoint.bin").exists());
    child.kill().expect("SIGKILL"); // Child::kill sends SIGKILL on Unix
    let status = child.wait().unwrap();
    assert!(!status.success(), "the run ended by itself: {status:?}");
    assert_files_complete(&k);
    let tc = time_of(&checkpoint(&k));
    let t_last = last_output_time(&k);
    assert!(tc > 0.0);
    assert!(
        tc >= t_last - every - 0.02 - 1e-9,
        "checkpoint at {tc}, last output at {t_last}"
    );
    let t_end = format!("{:.1}", (tc / every).ceil() * every + 0.2);
    ok(&houle(&[
        "resume",
        k.to_str().unwrap(),
        "--t-end",
        &t_end,
        "--quiet",
    ]));
    assert_files_complete(&k);
    let left: Vec<String> = std::fs::read_dir(&k)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporaries left after resume: {left:?}");
    ok(&run(&u, &["--t-end", &t_end, "--checkpoint-every", "1000"]));
    assert_same_run(&u, &k);
    for d in [k, u] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Ctrl-C (SIGINT) writes a checkpoint between two steps and exits with
/// 130; resuming it ends where an uninterrupted run ends. The scheduled
/// times are 0.5 s apart (~800 steps), so the signal usually lands
/// between two of them.
#[test]
fn ctrl_c_checkpoints_and_exits_130() {
    let (i, u) = (tmp("int"), tmp("int-ref"));
    let every = [
        "--set",
        "run.output_every=0.5",
        "--set",
        "run.probe_every=0.5",
    ];
    let child = spawn(&i, &[&every[..], &["--t-end", "100"]].concat());
    wait_for("the output at t = 0.5", || {
        std::fs::read_to_string(i.join("particles.pvd"))
            .is_ok_and(|t| t.matches("<DataSet").count() >= 2)
    });
    // let it go on a little, into the next interval (either way the
    // result must be the same)
    std::thread::sleep(Duration::from_millis(300));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill -INT");
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted at t =") && err.contains("houle resume"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_files_complete(&i);
    let json: serde_json::Value = serde_json::from_str(&read(&i.join("run.json"))).unwrap();
    assert_eq!(json["status"], "interrupted");
    let tc = time_of(&checkpoint(&i));
    assert!(tc >= 0.5, "{tc}");
    let t_end = format!("{:.1}", (tc / 0.5).ceil() * 0.5 + 0.5);
    ok(&houle(&[
        "resume",
        i.to_str().unwrap(),
        "--t-end",
        &t_end,
        "--quiet",
    ]));
    ok(&run(
        &u,
        &[
            &every[..],
            &["--t-end", &t_end, "--checkpoint-every", "1000"],
        ]
        .concat(),
    ));
    assert_same_run(&u, &i);
    for d in [i, u] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A run that goes unstable (c0 = 5 m/s against a ~6 m/s dam-break
/// front: the water is compressed far past ρ0) stops with exit code 3, a
/// diagnostic naming step, time, particle, field and value, and writes
/// the last good state.
#[test]
fn unstable_run_exits_3_and_writes_the_last_good_state() {
    let d = tmp("unstable");
    let o = run(&d, &["--set", "material.c0=5", "--t-end", "2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    for n in [
        "unstable at step",
        "t = ",
        "particle",
        "density",
        "last_good.vtp",
    ] {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    let t = read(&d.join("last_good.vtp"));
    assert!(t.trim_end().ends_with("</VTKFile>"));
    let json: serde_json::Value = serde_json::from_str(&read(&d.join("run.json"))).unwrap();
    assert!(json["status"].as_str().unwrap().starts_with("unstable"));
    let _ = std::fs::remove_dir_all(d);
}

/// The new options and `houle resume` refuse bad input with exit code 2.
#[test]
fn bad_resume_and_checkpoint_input_exits_2() {
    let d = tmp("bad-resume");
    std::fs::create_dir_all(&d).unwrap();
    let ds = d.to_str().unwrap();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["run", "dam-break", "--checkpoint-every", "0"],
            vec!["--checkpoint-every", "0", "> 0"],
        ),
        (
            vec!["run", "dam-break", "--checkpoint-every", "nan"],
            vec!["--checkpoint-every", "NaN"],
        ),
        (vec!["resume", ds], vec!["cannot resume", "checkpoint.bin"]),
        (
            vec!["resume", "/no/such/dir"],
            vec!["cannot resume", "/no/such/dir"],
        ),
        (vec!["resume"], vec!["DIR"]),
        (
            vec!["run", "dam-break", "--t-end", "1e12"],
            vec!["run.output_every", "at most 100000 particle outputs"],
        ),
    ];
    for (args, needles) in &cases {
        let o = houle(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
        }
    }
    std::fs::write(d.join("checkpoint.bin"), b"HOULECKP garbage").unwrap();
    let o = houle(&["resume", ds]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("not a usable checkpoint"), "{err}");
    let _ = std::fs::remove_dir_all(d);
}

/// A scene that needs more memory than is available is refused before
/// anything is allocated, with the estimate (the limit is lowered with
/// `HOULE_MAX_MEMORY` to stand for a small machine).
#[test]
fn a_scene_too_big_for_the_memory_is_refused_with_the_estimate() {
    let o = Command::new(env!("CARGO_BIN_EXE_houle"))
        .args(["run", "dam-break", "--quiet"])
        .env("HOULE_MAX_MEMORY", "1M")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for n in [
        "domain.dx",
        "needs about 2.",
        "MB",
        "5.151e3 fluid particles",
        "1.0 MB are available",
        "HOULE_MAX_MEMORY",
    ] {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}
