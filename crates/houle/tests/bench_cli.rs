//! `houle bench` on a tiny size: it runs, emits valid JSON with the
//! expected keys, and rejects bad arguments with exit code 2. Timings are
//! not checked (speed is measured by benchmarks, never asserted in tests).

use std::process::{Command, Output};

fn houle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_houle"))
        .args(args)
        .output()
        .expect("the houle binary runs")
}

#[test]
fn bench_json_has_the_expected_keys() {
    let out = houle(&[
        "bench",
        "--sizes",
        "400",
        "--models",
        "wcsph,seed-sph",
        "--threads",
        "1,2",
        "--steps",
        "2",
        "--warmup",
        "1",
        "--repeat",
        "1",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("houle bench --json prints JSON");
    for key in ["machine", "load_average_start", "stages", "results"] {
        assert!(doc.get(key).is_some(), "missing `{key}`");
    }
    // no measurement failed (a failed one is listed there, the others run)
    assert_eq!(doc["failed"].as_array().map(Vec::len), Some(0));
    let results = doc["results"].as_array().expect("results is a list");
    assert_eq!(results.len(), 4, "2 models x 2 thread counts");
    for r in results {
        for key in [
            "model",
            "n_fluid",
            "threads",
            "steps",
            "particle_steps_per_s",
            "ns_per_particle_step",
            "bytes_per_particle",
        ] {
            assert!(r.get(key).is_some(), "missing `{key}` in {r}");
        }
        for stage in ["neighbors", "density", "forces", "integrate", "total"] {
            assert!(
                r["ns_per_particle_step"][stage].is_number(),
                "stage {stage} in {r}"
            );
        }
        assert!(r["n_fluid"].as_u64().is_some_and(|n| n > 300), "{r}");
        assert!(
            r["bytes_per_particle"].as_f64().is_some_and(|b| b > 0.0),
            "{r}"
        );
    }
    assert!(results[1]["speedup_vs_1_thread"].is_number());
}

#[test]
fn bench_rejects_bad_arguments() {
    for args in [
        &["bench", "--sizes", "ten"][..],
        &["bench", "--threads", "0"],
        &["bench", "--models", "nope", "--sizes", "400"],
        &["bench", "--steps", "-1"],
    ] {
        let out = houle(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!out.stderr.is_empty(), "{args:?}");
    }
}
