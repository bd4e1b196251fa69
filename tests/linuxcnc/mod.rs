//! LinuxCNC's G-code interpreter for the tests: the `rs274ngc` library of the Debian package
//! `linuxcnc-uspace`, either installed or fetched with `apt-get download` and unpacked with
//! `dpkg -x` under `target/linuxcnc/` (the package itself does not install beside every
//! distribution's libraries; unpacked, it runs from its own folder).
//!
//! Two front ends of the one interpreter:
//! - the standalone `rs274` program, whose canon is an XYZABC machine: it reads the X Y Z A
//!   programs as they are;
//! - the interpreter's Python module `gcode` (what LinuxCNC's AXIS previews programs with,
//!   including its XYUV foam-cutter view), which asks the canon for the machine's axis mask:
//!   given the mask of an X Y U V machine, it reads the X Y U V programs as LinuxCNC running
//!   such a machine does, and refuses any other axis letter.
//!
//! Either way the interpreter's canonical moves come back with their positions in mm, and an
//! interpreter error fails the test with the interpreter's own message.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// One canonical move: `STRAIGHT_TRAVERSE` (rapid) or `STRAIGHT_FEED`, and the four axis
/// positions of the program's axis letters, in their order, mm.
#[derive(Debug, Clone, Copy)]
pub struct Move {
    pub rapid: bool,
    pub pos: [f64; 4],
}

/// The interpreter, found or unpacked: `root` is `/` or the folder the packages were
/// unpacked into.
pub struct Interpreter {
    root: PathBuf,
}

fn has_module(root: &Path) -> bool {
    std::fs::read_dir(root.join("usr/lib/python3/dist-packages")).is_ok_and(|mut d| {
        d.any(|e| {
            e.is_ok_and(|e| {
                let n = e.file_name();
                let n = n.to_string_lossy();
                n.starts_with("gcode.") && n.ends_with(".so")
            })
        })
    })
}

fn usable(root: &Path) -> bool {
    root.join("usr/bin/rs274").is_file() && has_module(root)
}

/// The interpreter: installed (`/usr/bin/rs274`), already unpacked under
/// `target/linuxcnc/root`, or fetched and unpacked there now when `apt-get` and `dpkg` are
/// present. `None`, with the reason printed, when none of these works.
pub fn interpreter() -> Option<Interpreter> {
    if usable(Path::new("/")) {
        return Some(Interpreter { root: "/".into() });
    }
    let base = crate::common::target_dir().join("linuxcnc");
    let root = base.join("root");
    if usable(&root) {
        return Some(Interpreter { root });
    }
    if Command::new("apt-get").arg("--version").output().is_err()
        || Command::new("dpkg-deb").arg("--version").output().is_err()
    {
        eprintln!(
            "LinuxCNC's interpreter (Debian package linuxcnc-uspace) is not installed and apt-get/dpkg are not available to fetch it: skipping the LinuxCNC interpreter check"
        );
        return None;
    }
    std::fs::create_dir_all(&base).expect("create target/linuxcnc");
    let lock = std::fs::File::create(base.join("lock")).expect("create the lock file");
    lock.lock().expect("lock target/linuxcnc");
    if usable(&root) {
        return Some(Interpreter { root });
    }
    match fetch(&base) {
        Ok(()) if usable(&root) => Some(Interpreter { root }),
        Ok(()) => {
            eprintln!(
                "linuxcnc-uspace unpacked without rs274 or its Python module gcode: skipping the LinuxCNC interpreter check"
            );
            None
        }
        Err(e) => {
            eprintln!(
                "LinuxCNC's interpreter could not be fetched ({e}); `apt-get update` may help: skipping the LinuxCNC interpreter check"
            );
            None
        }
    }
}

/// `apt-get download` linuxcnc-uspace and the Boost.Python library it links, then `dpkg -x`
/// both into `base/root` (made aside and renamed into place).
fn fetch(base: &Path) -> Result<(), String> {
    let debs = base.join("debs");
    let _ = std::fs::remove_dir_all(&debs);
    std::fs::create_dir_all(&debs).map_err(|e| e.to_string())?;
    let download = |pkg: &str| -> Result<(), String> {
        let o = Command::new("apt-get")
            .args(["download", pkg])
            .current_dir(&debs)
            .stdin(Stdio::null())
            .output()
            .map_err(|e| e.to_string())?;
        if o.status.success() {
            Ok(())
        } else {
            Err(format!(
                "apt-get download {pkg}: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            ))
        }
    };
    let list = |dir: &Path| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
            .unwrap_or_default();
        v.retain(|p| p.extension().is_some_and(|x| x == "deb"));
        v.sort();
        v
    };
    download("linuxcnc-uspace")?;
    let main = list(&debs)
        .into_iter()
        .next()
        .ok_or("apt-get download linuxcnc-uspace left no .deb")?;
    let o = Command::new("dpkg-deb")
        .args(["-f"])
        .arg(&main)
        .arg("Depends")
        .output()
        .map_err(|e| e.to_string())?;
    let depends = String::from_utf8_lossy(&o.stdout).into_owned();
    let boost = depends
        .split([',', '|', ' '])
        .find(|w| w.starts_with("libboost-python"))
        .ok_or("linuxcnc-uspace names no Boost.Python library")?
        .to_string();
    download(&boost)?;
    let fresh = base.join("root-new");
    let _ = std::fs::remove_dir_all(&fresh);
    for deb in list(&debs) {
        let o = Command::new("dpkg-deb")
            .arg("-x")
            .arg(&deb)
            .arg(&fresh)
            .output()
            .map_err(|e| e.to_string())?;
        if !o.status.success() {
            return Err(format!(
                "dpkg-deb -x {}: {}",
                deb.display(),
                String::from_utf8_lossy(&o.stderr).trim()
            ));
        }
    }
    let root = base.join("root");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::rename(&fresh, &root).map_err(|e| e.to_string())?;
    let _ = std::fs::remove_dir_all(&debs);
    Ok(())
}

/// The interpreter through its Python module: a canon with the axis mask given that records
/// the moves (positions reach the canon in inches, the preview's unit) and answers the
/// interpreter's questions as a millimetre machine with an empty tool table does.
const CANON: &str = r#"
import json, sys
import gcode
mask, path = int(sys.argv[1]), sys.argv[2]
empty_tool = (-1,) + (0.0,) * 12 + (0,)
class Canon:
    # No parameter file: the interpreter starts from its defaults.
    parameter_file = ""
    def __init__(self):
        self.moves = []
        self.calls = {}
    def straight_traverse(self, *a):
        self.moves.append([True] + [float(x) for x in a])
    def straight_feed(self, *a):
        self.moves.append([False] + [float(x) for x in a])
    def arc_feed(self, *a):
        raise RuntimeError("arc in a hot-wire program")
    def get_axis_mask(self): return mask
    def get_external_length_units(self): return 1.0
    def get_external_angular_units(self): return 1.0
    def get_block_delete(self): return False
    def check_abort(self): return False
    def get_tool(self, n): return empty_tool
    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        # Every other canon call (next_line, comment, set_feed_rate, dwell, spindle, offsets,
        # ...) is state the replay does not need.
        def call(*a):
            self.calls[name] = self.calls.get(name, 0) + 1
            return None
        return call
canon = Canon()
try:
    result, line = gcode.parse(path, canon, "", "", "")
except Exception as e:
    print(json.dumps({"error": "the canon failed: %s" % e, "moves": canon.moves}))
    sys.exit(0)
error = None
if result > gcode.MIN_ERROR:
    error = "%s (line %d)" % (gcode.strerror(result), line)
print(json.dumps({"error": error, "moves": canon.moves}))
"#;

/// Bits of LinuxCNC's axis mask.
fn mask_of(axes: [char; 4]) -> u32 {
    axes.iter()
        .map(|c| match c {
            'X' => 1,
            'Y' => 2,
            'Z' => 4,
            'A' => 8,
            'B' => 16,
            'C' => 32,
            'U' => 64,
            'V' => 128,
            'W' => 256,
            _ => panic!("axis letter {c}"),
        })
        .sum()
}

/// Index of an axis in the canon's `x y z a b c u v w`.
fn slot(c: char) -> usize {
    "XYZABCUVW".find(c).unwrap_or_else(|| panic!("axis {c}"))
}

impl Interpreter {
    fn lib_path(&self) -> String {
        let r = &self.root;
        format!(
            "{}:{}",
            r.join("usr/lib").display(),
            r.join("usr/lib/x86_64-linux-gnu").display()
        )
    }

    /// Reads `file` with the interpreter set up as a machine with exactly the axes `axes`:
    /// X Y Z A programs through the standalone `rs274`, any other set through the Python module
    /// with that axis mask. Panics with the interpreter's message when it reports an error.
    pub fn read(&self, file: &Path, axes: [char; 4]) -> Vec<Move> {
        let read = if axes == ['X', 'Y', 'Z', 'A'] {
            self.read_rs274(file, axes)
        } else {
            self.read_python(file, axes)
        };
        read.unwrap_or_else(|e| panic!("{e}"))
    }

    /// The Python module with the machine's axis mask: the moves, or the interpreter's error.
    pub fn read_python(&self, file: &Path, axes: [char; 4]) -> Result<Vec<Move>, String> {
        // The module is built for the distribution's own Python.
        let python = if Path::new("/usr/bin/python3").is_file() {
            "/usr/bin/python3"
        } else {
            "python3"
        };
        // The interpreter writes its parameter file into the working folder.
        let dir = tempfile::tempdir().unwrap();
        let out = Command::new(python)
            .current_dir(dir.path())
            .arg("-c")
            .arg(CANON)
            .arg(mask_of(axes).to_string())
            .arg(std::path::absolute(file).unwrap())
            .env("LD_LIBRARY_PATH", self.lib_path())
            .env(
                "PYTHONPATH",
                self.root.join("usr/lib/python3/dist-packages"),
            )
            .stdin(Stdio::null())
            .output()
            .expect("python3 runs");
        assert!(
            out.status.success(),
            "LinuxCNC's gcode module did not run on {}:\n{}",
            file.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
            panic!(
                "{e}: {}\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            )
        });
        if let Some(e) = v["error"].as_str() {
            return Err(format!(
                "LinuxCNC's interpreter (axes {axes:?}) rejects {}: {e}",
                file.display()
            ));
        }
        let slots = axes.map(slot);
        Ok(v["moves"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| {
                let m = m.as_array().unwrap();
                // [rapid, x, y, z, a, b, c, u, v, w]; linear axes in inches.
                let pos = slots.map(|s| {
                    let x = m[1 + s].as_f64().unwrap();
                    if (3..6).contains(&s) { x } else { x * 25.4 }
                });
                Move {
                    rapid: m[0].as_bool().unwrap(),
                    pos,
                }
            })
            .collect())
    }

    /// The standalone `rs274` (an XYZABC canon) in batch mode with an empty tool table: the
    /// moves, or the interpreter's error.
    pub fn read_rs274(&self, file: &Path, axes: [char; 4]) -> Result<Vec<Move>, String> {
        let dir = tempfile::tempdir().unwrap();
        let table = dir.path().join("empty.tbl");
        std::fs::write(&table, "").unwrap();
        let run = || {
            Command::new(self.root.join("usr/bin/rs274"))
                .arg("-t")
                .arg(&table)
                .arg("-g")
                .arg(std::path::absolute(file).unwrap())
                .current_dir(dir.path())
                .env("LD_LIBRARY_PATH", self.lib_path())
                .stdin(Stdio::null())
                .output()
                .expect("rs274 runs")
        };
        // The standalone interpreter now and then dies without a word when several run at
        // once; that is no verdict on the program, so it is asked again (a rejection says why).
        let mut out = run();
        for _ in 0..2 {
            if out.status.success() || !out.stdout.is_empty() || !out.stderr.is_empty() {
                break;
            }
            out = run();
        }
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        if !out.status.success() || text.to_lowercase().contains("error") {
            return Err(format!(
                "rs274 rejects {} ({}):\n{text}",
                file.display(),
                out.status
            ));
        }
        let slots = axes.map(slot);
        Ok(text
            .lines()
            .filter_map(|l| {
                let (rapid, rest) = if let Some(i) = l.find("STRAIGHT_TRAVERSE(") {
                    (true, &l[i + "STRAIGHT_TRAVERSE(".len()..])
                } else if let Some(i) = l.find("STRAIGHT_FEED(") {
                    (false, &l[i + "STRAIGHT_FEED(".len()..])
                } else {
                    return None;
                };
                let v: Vec<f64> = rest
                    .trim_end_matches(')')
                    .split(',')
                    .map(|x| x.trim().parse().unwrap_or_else(|_| panic!("rs274: {l}")))
                    .collect();
                assert!(v.len() >= 6, "rs274: {l}");
                Some(Move {
                    rapid,
                    pos: slots.map(|s| v[s]),
                })
            })
            .collect())
    }
}

/// Largest per-tower distance of `p = [x, y, u, v]` from the nearest synchronised point of
/// `path` (one common parameter along each segment).
pub fn path_distance(path: &[[f64; 4]], p: [f64; 4]) -> f64 {
    let mut best = f64::INFINITY;
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = [0, 1, 2, 3].map(|k| b[k] - a[k]);
        let len2: f64 = d.iter().map(|x| x * x).sum();
        let t = if len2 > 0.0 {
            ((0..4).map(|k| (p[k] - a[k]) * d[k]).sum::<f64>() / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = [0, 1, 2, 3].map(|k| a[k] + t * d[k]);
        let e1 = (p[0] - q[0]).hypot(p[1] - q[1]);
        let e2 = (p[2] - q[2]).hypot(p[3] - q[3]);
        best = best.min(e1.max(e2));
    }
    best
}

/// The cutting path of a program read back: the rapid the pass starts from, then every feed.
pub fn cutting_path(moves: &[Move]) -> Vec<[f64; 4]> {
    let first = moves
        .iter()
        .position(|m| !m.rapid)
        .expect("a program without a cutting move");
    let last = moves.iter().rposition(|m| !m.rapid).unwrap();
    assert!(
        moves[first..=last].iter().all(|m| !m.rapid),
        "a rapid inside the pass"
    );
    moves[first.saturating_sub(1)..=last]
        .iter()
        .map(|m| m.pos)
        .collect()
}
