//! The rapids of written hot-wire programs replayed against their foam blocks, from the files
//! alone: each `hotwire/M-<k>.gcode` is parsed (modal G0/G1, axis words kept from the last
//! move when a block leaves them out), the wire is the segment between the two tower points
//! (first tower at `z = 0`, second at `z = tower_separation_mm`), every G0 interpolates all
//! four axes linearly, and its distance to the block's box of `moulds.csv` (machine frame) is
//! measured along the whole rapid. Each program is replayed from both top corners of the
//! envelopes and from the end of every program of the run (the previous mould's among them).
#![allow(dead_code)]

use crate::common::{csv_real as f, read_csv};
use panelize::fabricate::hotwire::MachineProfile;
use std::path::Path;

/// One motion block read back: G0 or G1, and the axis words it gives (profile order).
#[derive(Debug, Clone, Copy)]
pub struct Motion {
    pub rapid: bool,
    pub words: [Option<f64>; 4],
    /// Line number in the file (from 1).
    pub line: usize,
}

/// The motion blocks of a program: comments left out, G0/G1 modal, a block with axis words
/// moves in the current motion mode.
pub fn parse(text: &str, axes: [char; 4]) -> Vec<Motion> {
    let mut out = Vec::new();
    let mut rapid: Option<bool> = None;
    for (n, raw) in text.lines().enumerate() {
        let mut line = String::new();
        let mut in_comment = false;
        for c in raw.chars() {
            match c {
                '(' => in_comment = true,
                ')' => in_comment = false,
                ';' if !in_comment => break,
                c if !in_comment => line.push(c.to_ascii_uppercase()),
                _ => {}
            }
        }
        let b: Vec<char> = line.chars().filter(|c| !c.is_whitespace()).collect();
        let mut words = [None; 4];
        let mut any = false;
        let mut i = 0;
        while i < b.len() {
            let letter = b[i];
            let mut j = i + 1;
            while j < b.len() && (b[j].is_ascii_digit() || "+-.".contains(b[j])) {
                j += 1;
            }
            let num: String = b[i + 1..j].iter().collect();
            let v: f64 = num
                .parse()
                .unwrap_or_else(|_| panic!("line {}: `{letter}{num}` in {raw:?}", n + 1));
            if letter == 'G' && (v == 0.0 || v == 1.0) {
                rapid = Some(v == 0.0);
            }
            if let Some(k) = axes.iter().position(|a| *a == letter) {
                words[k] = Some(v);
                any = true;
            }
            i = j;
        }
        if any {
            out.push(Motion {
                rapid: rapid.unwrap_or_else(|| panic!("line {}: axis words before G0/G1", n + 1)),
                words,
                line: n + 1,
            });
        }
    }
    out
}

/// Distance from a point to an axis-aligned box.
fn point_box(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> f64 {
    (0..3)
        .map(|k| (lo[k] - p[k]).max(0.0).max(p[k] - hi[k]))
        .map(|d| d * d)
        .sum::<f64>()
        .sqrt()
}

/// Distance from the wire at tower positions `q = [x, y, u, v]` to the box: the segment from
/// `(x, y, 0)` to `(u, v, sep)`, minimised along it (the distance is convex along a segment).
pub fn wire_box_distance(q: [f64; 4], sep: f64, lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let at = |t: f64| [q[0] + t * (q[2] - q[0]), q[1] + t * (q[3] - q[1]), t * sep];
    let (mut a, mut b) = (0.0, 1.0);
    for _ in 0..100 {
        let (m1, m2) = (a + (b - a) / 3.0, b - (b - a) / 3.0);
        if point_box(at(m1), lo, hi) <= point_box(at(m2), lo, hi) {
            b = m2;
        } else {
            a = m1;
        }
    }
    [0.0, 1.0, 0.5 * (a + b)]
        .iter()
        .map(|t| point_box(at(*t), lo, hi))
        .fold(f64::INFINITY, f64::min)
}

/// Smallest wire-to-box distance along a rapid from `p` to `q` (all axes linear), sampled
/// every 0.25 mm of the farther-moving tower.
pub fn rapid_clearance(p: [f64; 4], q: [f64; 4], sep: f64, lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let travel = (q[0] - p[0])
        .hypot(q[1] - p[1])
        .max((q[2] - p[2]).hypot(q[3] - p[3]));
    let steps = ((travel / 0.25).ceil() as usize).clamp(1, 200_000);
    (0..=steps)
        .map(|j| {
            let s = j as f64 / steps as f64;
            let m = [0, 1, 2, 3].map(|k| p[k] + s * (q[k] - p[k]));
            wire_box_distance(m, sep, lo, hi)
        })
        .fold(f64::INFINITY, f64::min)
}

/// One program's replay: smallest clearance of its rapids from a start, where it occurs, and
/// where the program leaves the wire.
pub struct Replay {
    pub clearance: f64,
    pub line: usize,
    pub end: [f64; 4],
}

/// Replays `moves` from `start`: every rapid's clearance to the block, and the end position.
pub fn replay(moves: &[Motion], start: [f64; 4], sep: f64, lo: [f64; 3], hi: [f64; 3]) -> Replay {
    let mut pos = start;
    let mut r = Replay {
        clearance: f64::INFINITY,
        line: 0,
        end: start,
    };
    for m in moves {
        let q = [0, 1, 2, 3].map(|k| m.words[k].unwrap_or(pos[k]));
        if m.rapid {
            let c = rapid_clearance(pos, q, sep, lo, hi);
            if c < r.clearance {
                r.clearance = c;
                r.line = m.line;
            }
        }
        pos = q;
    }
    r.end = pos;
    r
}

/// The block of a `moulds.csv` row in the machine frame.
pub fn block(row: &std::collections::BTreeMap<String, String>) -> ([f64; 3], [f64; 3]) {
    let lo = [f(row, "min_x_mm"), f(row, "min_y_mm"), f(row, "min_z_mm")];
    let hi = [
        lo[0] + f(row, "block_x_mm"),
        lo[1] + f(row, "block_y_mm"),
        lo[2] + f(row, "block_z_mm"),
    ];
    (lo, hi)
}

/// Every program of the output folder `out` replayed from both top corners of the envelopes
/// and from the end of every program of the run; panics where a rapid comes within 10 mm of
/// its block. Returns the smallest clearance found (mm) and the number of replays.
pub fn assert_rapids_clear(out: &Path, profile: &MachineProfile) -> (f64, usize) {
    let moulds = read_csv(&out.join("moulds.csv"));
    assert!(!moulds.is_empty(), "no moulds in {}", out.display());
    let sep = profile.tower_separation_mm;
    let (a, b) = (&profile.first_tower, &profile.second_tower);
    let programs: Vec<(String, Vec<Motion>)> = moulds
        .iter()
        .map(|m| {
            let id = m["id"].clone();
            let text = std::fs::read_to_string(out.join(format!("hotwire/{id}.gcode"))).unwrap();
            (id, parse(&text, profile.axes))
        })
        .collect();
    // Where each program leaves the wire (its end does not depend on where it started: its
    // last move gives all four axes).
    let corner_lo = [a.x_min_mm, a.y_max_mm, b.x_min_mm, b.y_max_mm];
    let corner_hi = [a.x_max_mm, a.y_max_mm, b.x_max_mm, b.y_max_mm];
    let ends: Vec<(String, [f64; 4])> = programs
        .iter()
        .zip(&moulds)
        .map(|((id, moves), m)| {
            let (lo, hi) = block(m);
            (
                format!("the end of {id}"),
                replay(moves, corner_lo, sep, lo, hi).end,
            )
        })
        .collect();
    let mut starts = vec![
        ("the top corner at the low end of x".to_string(), corner_lo),
        ("the top corner at the high end of x".to_string(), corner_hi),
    ];
    starts.extend(ends);
    let mut worst = f64::INFINITY;
    let mut count = 0;
    for ((id, moves), m) in programs.iter().zip(&moulds) {
        let (lo, hi) = block(m);
        assert!(
            moves.iter().any(|m| m.rapid),
            "{id}: a program without a rapid"
        );
        for (name, start) in &starts {
            let r = replay(moves, *start, sep, lo, hi);
            assert!(
                r.clearance >= 10.0 - 1e-6,
                "{id} started from {name} {start:?}: the rapid of line {} passes {:.3} mm from the block {lo:?}..{hi:?}",
                r.line,
                r.clearance
            );
            worst = worst.min(r.clearance);
            count += 1;
        }
    }
    (worst, count)
}

/// LinuxCNC's interpreter reads every program (the profile's axes) and traverses the same
/// rapids the replay checked: its first traverse rises on the vertical axes alone, and every
/// later one goes where the parsed program's does. Returns the programs read, or `None`
/// without the interpreter.
pub fn assert_linuxcnc_rapids(out: &Path, profile: &MachineProfile) -> Option<usize> {
    let lcnc = crate::linuxcnc::interpreter()?;
    let moulds = read_csv(&out.join("moulds.csv"));
    for m in &moulds {
        let id = &m["id"];
        let file = out.join(format!("hotwire/{id}.gcode"));
        let text = std::fs::read_to_string(&file).unwrap();
        let parsed = parse(&text, profile.axes);
        let start = [0.0; 4];
        // The parsed program's positions from LinuxCNC's own start (every axis at 0).
        let mut pos = start;
        let mut ours = Vec::new();
        for mv in &parsed {
            pos = [0, 1, 2, 3].map(|k| mv.words[k].unwrap_or(pos[k]));
            ours.push((mv.rapid, pos));
        }
        let theirs = lcnc.read(&file, profile.axes);
        assert_eq!(
            theirs.len(),
            ours.len(),
            "{id}: LinuxCNC reads {} moves, the file has {}",
            theirs.len(),
            ours.len()
        );
        for (k, (t, (rapid, p))) in theirs.iter().zip(&ours).enumerate() {
            assert_eq!(t.rapid, *rapid, "{id}: move {k}");
            for i in 0..4 {
                assert!(
                    (t.pos[i] - p[i]).abs() < 1e-6,
                    "{id} move {k}: LinuxCNC at {:?}, the file at {p:?}",
                    t.pos
                );
            }
        }
        let first = parsed.first().expect("a program without moves");
        assert!(
            first.rapid
                && first.words[0].is_none()
                && first.words[2].is_none()
                && first.words[1].is_some()
                && first.words[3].is_some(),
            "{id}: the first move is not a rise on the vertical axes: {first:?}"
        );
    }
    Some(moulds.len())
}
