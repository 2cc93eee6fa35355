//! The bad-input corpus: every file under `tests/data/bad/` starts with
//! `# expect: <text>`; loading it must fail with an input error whose
//! message contains that text, `softgran run` must exit with code 2 and
//! print it, and nothing may be written.

use std::path::PathBuf;
use std::process::Command;

use softgran::derived::Derived;
use softgran::scene::Scene;

fn corpus() -> Vec<(PathBuf, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad");
    let mut files: Vec<(PathBuf, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let expect = text
                .lines()
                .next()
                .and_then(|l| l.strip_prefix("# expect: "))
                .unwrap_or_else(|| panic!("{} has no '# expect:' line", p.display()))
                .to_string();
            (p, expect)
        })
        .collect();
    files.sort();
    files
}

#[test]
fn corpus_is_large_enough() {
    assert!(corpus().len() >= 20, "at least 20 bad scenes");
}

#[test]
fn library_reports_the_expected_message() {
    for (path, expect) in corpus() {
        let file = path.display().to_string();
        let message = match Scene::load(&path, &[]) {
            Err(e) => e.to_string(),
            // Some problems only show when the state is built (a lattice that does not fit).
            Ok(scene) => {
                match softgran::init::initial_state(&scene, &Derived::new(&scene), &file) {
                    Err(e) => e.to_string(),
                    Ok(_) => panic!("{file}: accepted, expected an error containing {expect:?}"),
                }
            }
        };
        assert!(
            message.contains(&expect),
            "{file}:\n  expected: {expect}\n  got:      {message}"
        );
        assert!(
            message.starts_with(&file),
            "the message names the file: {message}"
        );
    }
}

#[test]
fn binary_exits_2_and_writes_nothing() {
    for (path, expect) in corpus() {
        let work = tempfile::tempdir().unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_softgran"))
            .arg("run")
            .arg(&path)
            .current_dir(work.path())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {stderr}", path.display());
        assert!(stderr.contains(&expect), "{}: {stderr}", path.display());
        let written: Vec<_> = std::fs::read_dir(work.path()).unwrap().collect();
        assert!(written.is_empty(), "{}: wrote {written:?}", path.display());
    }
}

#[test]
fn bad_overrides_are_input_errors() {
    let cases = [
        ("box.volume_fraction", "--set expects key.path=value"),
        ("version.x=1", "<command line>: version: is not a table"),
        ("box..n=3", "<command line>: box..n: empty key in the path"),
        (
            "box.n_particles=many",
            "box.n_particles: invalid type: string \"many\"",
        ),
    ];
    for (item, expect) in cases {
        let err = Scene::from_toml_str("version = 1", "t.toml", &[item.to_string()]).unwrap_err();
        assert!(err.to_string().contains(expect), "{item}: {err}");
    }
}

#[test]
fn missing_file_is_an_input_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_softgran"))
        .args(["check", "/nonexistent/scene.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("/nonexistent/scene.toml: <file>: cannot read")
    );
}
