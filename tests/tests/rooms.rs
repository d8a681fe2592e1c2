//! The host's rooms (ARCHITECTURE.md): each crate's manifest names what it may use, and these
//! tests read the manifests so that a forbidden dependency fails the suite, not just review.
//! Tasks and learners never import each other or the runner; the runner knows no command line.

use std::path::Path;

/// The `metaprim-*` crates a manifest depends on, in `[dependencies]` and
/// `[dev-dependencies]` alike (a test that needs a task and a learner belongs to the study).
fn metaprim_deps(manifest: &str) -> Vec<String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(manifest);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let mut section = String::new();
    let mut deps = Vec::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with('[') {
            section = line.to_string();
            continue;
        }
        if !(section.contains("dependencies")) {
            continue;
        }
        let name = line.split(['=', '.', ' ']).next().unwrap_or("");
        if name.starts_with("metaprim-") {
            deps.push(name.to_string());
        }
    }
    deps
}

fn assert_none_of(manifest: &str, forbidden: &[&str]) {
    let deps = metaprim_deps(manifest);
    assert!(
        !deps.is_empty() || manifest.contains("episode"),
        "{manifest}: no deps read"
    );
    for f in forbidden {
        assert!(
            !deps.iter().any(|d| d == f),
            "{manifest} depends on {f}, which its room may not use (ARCHITECTURE.md)"
        );
    }
}

#[test]
fn tasks_know_no_learner_runner_link_or_cli() {
    assert_none_of(
        "host/tasks/Cargo.toml",
        &[
            "metaprim-learners",
            "metaprim-study",
            "metaprim-link",
            "metaprim-host",
        ],
    );
}

#[test]
fn learners_know_no_task_or_runner() {
    assert_none_of(
        "host/learners/Cargo.toml",
        &["metaprim-tasks", "metaprim-study", "metaprim-host"],
    );
}

#[test]
fn the_runner_knows_no_command_line() {
    assert_none_of("host/study/Cargo.toml", &["metaprim-host"]);
}

#[test]
fn the_vocabulary_and_the_link_stand_alone() {
    assert_none_of(
        "host/episode/Cargo.toml",
        &[
            "metaprim-tasks",
            "metaprim-learners",
            "metaprim-study",
            "metaprim-link",
            "metaprim-host",
        ],
    );
    assert_none_of(
        "host/link/Cargo.toml",
        &[
            "metaprim-tasks",
            "metaprim-learners",
            "metaprim-study",
            "metaprim-host",
        ],
    );
}

/// The parser itself: it finds the dependencies it must find (so the tests above can fail).
#[test]
fn the_manifest_reader_sees_the_study_crates_dependencies() {
    let deps = metaprim_deps("host/study/Cargo.toml");
    for d in ["metaprim-tasks", "metaprim-learners", "metaprim-episode"] {
        assert!(deps.iter().any(|x| x == d), "{deps:?}");
    }
}
