//! Issue 24, "nothing lost, round two": a command never deletes or overwrites what it did not
//! write, one writer per results directory, and a damaged checkpoint is refused. Each test
//! is one of the failures the issue lists (before the change each exited 0 and lost data).

mod common;
use common::{cannon_to, metaprim, tmp};
use std::path::Path;
use std::time::{Duration, Instant};

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A results directory holding someone else's files (a thesis, a sub-folder) is refused, also
/// with `--force`, for a study and a λ sweep; the files stay.
#[test]
fn foreign_files_are_never_replaced_or_removed() {
    for sweep in [false, true] {
        let d = tmp("lost-foreign");
        std::fs::write(d.join("thesis.tex"), "mine").unwrap();
        std::fs::create_dir(d.join("figures")).unwrap();
        for force in [false, true] {
            let mut extra = vec![];
            if sweep {
                extra.push("--lambda-sweep");
            }
            if force {
                extra.push("--force");
            }
            let o = cannon_to(&d, &extra);
            assert_eq!(o.status.code(), Some(2), "sweep {sweep} force {force}");
            assert!(stderr(&o).contains("did not write"), "{}", stderr(&o));
            assert_eq!(
                std::fs::read_to_string(d.join("thesis.tex")).unwrap(),
                "mine"
            );
            assert!(d.join("figures").is_dir());
            assert!(!d.join("curve.csv").exists());
        }
    }
}

/// `--force` replaces our own results, in a study's directory and a sweep's, and a sweep
/// leaves nothing beside its directory.
#[test]
fn force_replaces_only_our_files() {
    let parent = tmp("lost-force");
    let d = parent.join("sweep");
    let o = cannon_to(&d, &["--lambda-sweep"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = cannon_to(&d, &["--lambda-sweep", "--force", "--seed", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("lambda-0.25/curve.csv").is_file());
    let beside: Vec<_> = std::fs::read_dir(&parent)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(beside, vec![std::ffi::OsString::from("sweep")]);
    let inside: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n != ".metaprim.lock")
        .collect();
    assert!(inside.is_empty(), "left behind: {inside:?}");
}

/// A PNG is written only to a `.png` name: never over a study's `curve.csv`, nor to `x.txt`
/// or `x.jpgx`.
#[test]
fn pictures_go_only_to_png_names() {
    let d = tmp("lost-png");
    let study = d.join("study");
    let o = cannon_to(&study, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let curve = std::fs::read(study.join("curve.csv")).unwrap();
    let s = study.to_str().unwrap();
    for out in ["curve.csv", "x.txt", "x.jpgx"] {
        let p = study.join(out);
        let o = metaprim(&["plot", s, "--out", p.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "plot --out {out}");
        assert!(stderr(&o).contains(".png"), "{}", stderr(&o));
    }
    let p = d.join("x.jpgx");
    let o = metaprim(&["darts", "--robot", "wam", "--picture", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!p.exists());
    assert_eq!(std::fs::read(study.join("curve.csv")).unwrap(), curve);
}

/// A symlink planted under a temporary file's old name (`.curve.csv.tmp`) is someone else's
/// file: the study is refused and the link's target is untouched. Our own temporaries are
/// created exclusively under fresh names (`create_tmp`), never through a link.
#[test]
fn a_planted_symlink_is_never_written_through() {
    let d = tmp("lost-symlink");
    let target = d.join("precious.txt");
    std::fs::write(&target, "precious").unwrap();
    let out = d.join("out");
    std::fs::create_dir(&out).unwrap();
    std::os::unix::fs::symlink(&target, out.join(".curve.csv.tmp")).unwrap();
    let o = cannon_to(&out, &["--force"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "precious");
    // The temporary of a write is created with O_EXCL | O_NOFOLLOW under a fresh name.
    let p = d.join("file.csv");
    let (tmp, _f) = metaprim_study::files::create_tmp(&p, "").unwrap();
    assert!(std::fs::symlink_metadata(&tmp).unwrap().is_file());
}

/// One writer per results directory: while a study holds the lock, a second is refused at
/// once (exit 2), naming the holder's pid; the lock ends with its holder.
#[test]
fn a_second_writer_is_refused_at_once() {
    let d = tmp("lost-lock");
    let lock = metaprim_study::files::lock_dir(&d, "--out").unwrap();
    let o = cannon_to(&d, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains(&format!("pid {}", std::process::id())),
        "{err}"
    );
    assert!(!d.join("curve.csv").exists());
    // Also a resume and a forced run.
    let o = cannon_to(&d, &["--force"]);
    assert_eq!(o.status.code(), Some(2));
    drop(lock);
    let o = cannon_to(&d, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The study whose checkpoint the damage tests resume: long enough (several seconds in the
/// test profile on an idle machine; 20 000 shots took under 0.5 s and ended before the signal)
/// that the SIGINT sent 200 ms after its first checkpoint lands mid-run.
const CK: [&str; 9] = [
    "cannon",
    "--runs",
    "2",
    "--shots",
    "400000",
    "--bandwidths",
    "0.5,1.2",
    "--checkpoint-secs",
    "0",
];

/// A checkpoint of CK in `dir`: the study is stopped by SIGINT once its first checkpoint is
/// written (at its start).
fn interrupted(dir: &Path) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_metaprim"))
        .args(CK)
        .args(["--out", dir.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !dir.join("checkpoint.bin").exists() {
        assert!(t0.elapsed() < Duration::from_secs(60), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(200));
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let status = child.wait().unwrap();
    assert!(
        dir.join("checkpoint.bin").exists(),
        "the study ended ({status}) without its checkpoint"
    );
}

/// One way of damaging the checkpoint file at the path given.
type Damage = Box<dyn Fn(&Path)>;

fn resume(dir: &Path) -> std::process::Output {
    let mut args: Vec<&str> = CK.to_vec();
    args.extend(["--resume", dir.to_str().unwrap()]);
    metaprim(&args)
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

/// Every single-bit flip (at 24 places over the file: header, body, its end), a trailing byte,
/// a cut, a FIFO, `/dev/zero` and a file over the size cap: each resume is refused (exit 2,
/// "damaged"), at once, and writes no results. The undamaged checkpoint resumes.
#[test]
fn damaged_checkpoints_are_refused() {
    let root = tmp("lost-damage");
    let good = root.join("good");
    interrupted(&good);
    let bytes = std::fs::read(good.join("checkpoint.bin")).unwrap();
    let n = bytes.len();
    let mut cases: Vec<(String, Damage)> = Vec::new();
    let places: Vec<usize> = (0..24)
        .map(|k| match k {
            0..=7 => k * 3,                  // the header
            8..=15 => (n / 8) * (k - 7) - 1, // the body
            _ => n - 1 - (k - 16) * 5,       // its end
        })
        .collect();
    for (k, &i) in places.iter().enumerate() {
        let b = bytes.clone();
        cases.push((
            format!("bit {} of byte {i}", k % 8),
            Box::new(move |p: &Path| {
                let mut b = b.clone();
                b[i] ^= 1 << (k % 8);
                std::fs::write(p, &b).unwrap();
            }),
        ));
    }
    let b = bytes.clone();
    cases.push((
        "a trailing byte".into(),
        Box::new(move |p: &Path| {
            let mut b = b.clone();
            b.push(0);
            std::fs::write(p, &b).unwrap();
        }),
    ));
    let b = bytes.clone();
    cases.push((
        "cut short".into(),
        Box::new(move |p: &Path| std::fs::write(p, &b[..b.len() - 1]).unwrap()),
    ));
    cases.push((
        "a FIFO".into(),
        Box::new(|p: &Path| {
            std::fs::remove_file(p).unwrap();
            let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
            // SAFETY: mkfifo(3) on a NUL-terminated path.
            assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        }),
    ));
    cases.push((
        "a link to /dev/zero".into(),
        Box::new(|p: &Path| {
            std::fs::remove_file(p).unwrap();
            std::os::unix::fs::symlink("/dev/zero", p).unwrap();
        }),
    ));
    cases.push((
        "3 GiB (sparse)".into(),
        Box::new(|p: &Path| std::fs::File::create(p).unwrap().set_len(3 << 30).unwrap()),
    ));
    for (k, (what, damage)) in cases.iter().enumerate() {
        let d = root.join(format!("case-{k}"));
        copy_dir(&good, &d);
        damage(&d.join("checkpoint.bin"));
        let o = resume(&d);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(&o));
        // A FIFO or a link in the directory is refused before it is read, as a file this
        // program did not write.
        let e = stderr(&o);
        assert!(
            e.contains("damaged") || e.contains("did not write"),
            "{what}: {e}"
        );
        assert!(!d.join("curve.csv").exists(), "{what}: results written");
        let _ = std::fs::remove_dir_all(&d);
    }
    eprintln!("{} damaged checkpoints refused", cases.len());
    let o = resume(&good);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(good.join("curve.csv").is_file());
}

/// A checkpoint interval below the floor is refused; `--no-checkpoint` writes none.
#[test]
fn checkpoint_interval_has_a_floor_and_can_be_off() {
    let d = tmp("lost-interval");
    let o = cannon_to(&d.join("a"), &["--checkpoint-secs", "1e-9"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--checkpoint-secs"), "{}", stderr(&o));
    let o = cannon_to(&d.join("b"), &["--no-checkpoint"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("b/curve.csv").is_file());
}
