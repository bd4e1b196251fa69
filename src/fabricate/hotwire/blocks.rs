//! The G-code blocks of a machine profile (`wire.on`, `wire.off`, `program.header`,
//! `program.footer`) read as G-code: every word parsed, every G and M code one a hot-wire
//! program can carry at that place, and every move kept inside the envelopes at the height the
//! programs expect and leave the wire (the top of the envelopes).

use super::Envelope;
use crate::math::Real;

/// Longest profile block, characters (LinuxCNC reads lines of up to 255).
pub const MAX_BLOCK_CHARS: usize = 200;
/// Most lines in `program.header` or `program.footer`.
pub const MAX_PROGRAM_LINES: usize = 100;

/// Where a block stands in every program.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Place {
    /// `wire.on`: switches the wire on before the pre-heat dwell.
    WireOn,
    /// `wire.off`: switches it off after the lead-out.
    WireOff,
    /// `program.header`: before the approach.
    Header,
    /// `program.footer`: after the retract.
    Footer,
}

/// What the blocks are checked against.
pub(super) struct Machine<'a> {
    /// Axis letters: first tower horizontal, vertical; second tower horizontal, vertical.
    pub axes: [char; 4],
    /// First tower's envelope.
    pub first: &'a Envelope,
    /// Second tower's envelope.
    pub second: &'a Envelope,
}

impl Machine<'_> {
    /// The height the programs leave the wire at and expect it at: the lower top.
    fn top(&self) -> Real {
        self.first.y_max_mm.min(self.second.y_max_mm)
    }

    fn axis_list(&self) -> String {
        self.axes
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// What the header or footer has set so far, line by line.
#[derive(Debug, Default)]
pub(super) struct State {
    /// `G21` seen.
    pub millimetres: bool,
    /// `G90` seen.
    pub absolute: bool,
    /// `M2` or `M30` seen (the footer's end).
    pub ended: bool,
}

/// One word: its letter (upper case), value and the number as written.
struct Word<'a> {
    letter: char,
    value: Real,
    text: &'a str,
}

/// The words of one block, comments left out.
fn words(line: &str) -> Result<Vec<Word<'_>>, String> {
    let count = line.chars().count();
    if count > MAX_BLOCK_CHARS {
        return Err(format!(
            "{count} characters: a block has at most {MAX_BLOCK_CHARS}"
        ));
    }
    if let Some(c) = line.chars().find(|c| !(c.is_ascii_graphic() || *c == ' ')) {
        return Err(format!(
            "the character {:?} is not G-code (printable ASCII only)",
            c
        ));
    }
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i] as char;
        match c {
            ' ' => i += 1,
            '(' => {
                let close = line[i + 1..]
                    .find(')')
                    .ok_or("a comment `(` without its `)`")?;
                if line[i + 1..i + 1 + close].contains('(') {
                    return Err("a `(` inside a comment".into());
                }
                i += close + 2;
            }
            ';' => break,
            ')' => return Err("a `)` without its `(`".into()),
            '#' | '[' | ']' => {
                return Err(
                    "parameters and expressions (`#`, `[..]`) are not read in a profile: write the number"
                        .into(),
                );
            }
            '/' => return Err("block delete `/` is not read in a profile".into()),
            c if c.is_ascii_alphabetic() => {
                let start = i + 1;
                let mut j = start;
                if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
                    j += 1;
                }
                let digits_from = j;
                let mut dot = false;
                while j < b.len() && (b[j].is_ascii_digit() || (b[j] == b'.' && !dot)) {
                    dot |= b[j] == b'.';
                    j += 1;
                }
                let text = &line[start..j];
                let has_digit = line[digits_from..j].bytes().any(|d| d.is_ascii_digit());
                let value = if has_digit {
                    text.parse::<Real>().ok()
                } else {
                    None
                };
                let Some(value) = value.filter(|v| v.is_finite()) else {
                    return Err(format!(
                        "`{}` is not followed by a number",
                        c.to_ascii_uppercase()
                    ));
                };
                out.push(Word {
                    letter: c.to_ascii_uppercase(),
                    value,
                    text,
                });
                i = j;
            }
            c => return Err(format!("`{c}` is not G-code")),
        }
    }
    Ok(out)
}

/// A G or M number in tenths (`G61.1` → 611), or `None` when it is no such code.
fn code(w: &Word) -> Option<i64> {
    let t = w.value * 10.0;
    let r = t.round();
    ((t - r).abs() < 1e-6 && (0.0..=99_999.0).contains(&r)).then_some(r as i64)
}

fn name(letter: char, tenths: i64) -> String {
    if tenths % 10 == 0 {
        format!("{letter}{}", tenths / 10)
    } else {
        format!("{letter}{}.{}", tenths / 10, tenths % 10)
    }
}

/// Wire switching M codes: spindle, coolant, digital and analog outputs, user M codes.
fn switches(m: i64) -> bool {
    matches!(m, 3..=5 | 7..=9 | 62..=65 | 67 | 68 | 100..=199)
}

fn switches_off(m: i64) -> bool {
    matches!(m, 5 | 9 | 63 | 65)
}

fn switches_on(m: i64) -> bool {
    matches!(m, 3 | 4 | 7 | 8 | 62 | 64)
}

const SWITCHING: &str = "M3 S.., M4, M5, M7, M8, M9, M62..M65 P.., M67/M68 E.. Q.., M100..M199";

/// Checks one block at its place in the program; the error says what is wrong and what works.
pub(super) fn check(
    place: Place,
    line: &str,
    machine: &Machine,
    state: &mut State,
) -> Result<(), String> {
    let words = words(line)?;
    if state.ended {
        return Err("follows the program end (M2 or M30), where no controller reads it".into());
    }
    let wire = matches!(place, Place::WireOn | Place::WireOff);
    if wire && words.is_empty() {
        return Err(format!(
            "switches nothing: give one block such as {SWITCHING}"
        ));
    }
    let mut gs = Vec::new();
    let mut ms = Vec::new();
    let mut seen: Vec<char> = Vec::new();
    let mut axis = [None; 4];
    for (k, w) in words.iter().enumerate() {
        match w.letter {
            'G' => gs.push(code(w).ok_or_else(|| format!("G{} is not a G code", w.text))?),
            'M' => ms.push(
                code(w)
                    .filter(|c| c % 10 == 0)
                    .map(|c| c / 10)
                    .ok_or_else(|| format!("M{} is not an M code", w.text))?,
            ),
            l => {
                if seen.contains(&l) {
                    return Err(format!("two `{l}` words in one block"));
                }
                seen.push(l);
                if let Some(a) = machine.axes.iter().position(|c| *c == l) {
                    axis[a] = Some(w.value);
                } else if "XYZABCUVW".contains(l) {
                    return Err(format!(
                        "`{l}` is not an axis of this machine ({})",
                        machine.axis_list()
                    ));
                } else if l == 'N' {
                    if k != 0 || w.value < 0.0 || w.value.fract() != 0.0 {
                        return Err("a line number `N` comes first, a whole number".into());
                    }
                } else if !"SFPQE".contains(l) {
                    return Err(format!(
                        "`{l}` words are not read in a profile (G, M, S, F, P, Q, E, N and the axes {} are)",
                        machine.axis_list()
                    ));
                }
            }
        }
    }
    let value = |l: char| words.iter().find(|w| w.letter == l).map(|w| w.value);
    let mut moves = false;
    let mut dwell = false;
    for &g in &gs {
        match g {
            0 => moves = true,
            40 => dwell = true,
            170
            | 210
            | 400
            | 490
            | 540..=590
            | 591..=593
            | 610
            | 611
            | 640
            | 800
            | 900
            | 901
            | 911
            | 930
            | 940 => {}
            200 => {
                return Err(
                    "G20 sets inches; the programs are written in millimetres: use G21".into(),
                );
            }
            910 => {
                return Err(
                    "G91 makes moves incremental; the programs give absolute positions: use G90"
                        .into(),
                );
            }
            10 => {
                return Err(
                    "G1 in a profile: move with G0 at the top of the envelopes (the wire is cold there)"
                        .into(),
                );
            }
            g => {
                return Err(format!(
                    "{} is not read in a profile (G0, G4, G17, G21, G40, G49, G54..G59.3, G61, G61.1, G64, G80, G90, G90.1, G91.1, G93, G94 are)",
                    name('G', g)
                ));
            }
        }
        if g == 210 {
            state.millimetres = true;
        }
        if g == 900 {
            state.absolute = true;
        }
    }
    if gs.iter().filter(|g| matches!(**g, 0 | 40)).count() > 1 {
        return Err("two motions (G0, G4) in one block".into());
    }
    if wire {
        if !gs.is_empty() {
            return Err(format!(
                "one block that switches the wire, with no G code: such as {SWITCHING}"
            ));
        }
        if ms.len() != 1 || !switches(ms[0]) {
            return Err(format!("one M code that switches the wire: {SWITCHING}"));
        }
        if place == Place::WireOn && switches_off(ms[0]) {
            return Err(format!(
                "M{} switches off; `wire.on` needs one that switches on, such as M3 S.. or M8",
                ms[0]
            ));
        }
        if place == Place::WireOff && switches_on(ms[0]) {
            return Err(format!(
                "M{} switches on; `wire.off` needs one that switches off, such as M5 or M9",
                ms[0]
            ));
        }
        if value('F').is_some() {
            return Err("an F word in a wire block: the feed is the program's".into());
        }
    }
    for &m in &ms {
        match m {
            0 | 1 => {}
            2 | 30 if place == Place::Footer => state.ended = true,
            2 | 30 => {
                return Err(format!(
                    "M{m} ends the program before the cut; end it in `program.footer`"
                ));
            }
            m if switches(m) => {}
            m => {
                return Err(format!(
                    "M{m} is not read in a profile (pauses M0, M1; the program end M2, M30 in the footer; wire switching {SWITCHING} are)"
                ));
            }
        }
    }
    let group = |set: &[i64]| ms.iter().filter(|m| set.contains(m)).count() > 1;
    if group(&[0, 1, 2, 30]) || group(&[3, 4, 5]) || ms.len() > 4 {
        return Err("two M codes of one modal group, or more than four, in one block".into());
    }
    // Parameters only where a code reads them.
    let reads_p = dwell || ms.iter().any(|m| matches!(m, 62..=66 | 100..=199)) || gs.contains(&640);
    let reads_q = ms.iter().any(|m| matches!(m, 66..=68 | 100..=199)) || gs.contains(&640);
    let reads_e = ms.iter().any(|m| matches!(m, 66..=68));
    for (l, reads) in [('P', reads_p), ('Q', reads_q), ('E', reads_e)] {
        if value(l).is_some() && !reads {
            return Err(format!(
                "a `{l}` word with no code in the block that reads it"
            ));
        }
    }
    if let Some(s) = value('S')
        && !(0.0..=100_000.0).contains(&s)
    {
        return Err(format!("S{s} is out of range: give 0 to 100000"));
    }
    if let Some(f) = value('F')
        && !(f > 0.0 && f <= 100_000.0)
    {
        return Err(format!(
            "F{f} is out of range: give above 0, at most 100000"
        ));
    }
    if dwell {
        match value('P') {
            Some(p) if (0.0..=600.0).contains(&p) => {}
            _ => return Err("G4 needs P, the dwell in seconds from 0 to 600".into()),
        }
    }
    let given = axis.iter().any(|a| a.is_some());
    if given && !moves {
        return Err("axis words need G0 in the same block".into());
    }
    if moves && given {
        let top = machine.top();
        let [h1, v1, h2, v2] = machine.axes;
        for (k, tower, env, horizontal) in [
            (0, "first", machine.first, true),
            (1, "first", machine.first, false),
            (2, "second", machine.second, true),
            (3, "second", machine.second, false),
        ] {
            let Some(v) = axis[k] else { continue };
            let (lo, hi) = if horizontal {
                (env.x_min_mm, env.x_max_mm)
            } else {
                (env.y_min_mm, env.y_max_mm)
            };
            if !(v >= lo - 1e-9 && v <= hi + 1e-9) {
                return Err(format!(
                    "{}{} is outside the {tower} tower's envelope ({} to {})",
                    machine.axes[k],
                    words_text(&words, machine.axes[k]),
                    lo,
                    hi
                ));
            }
        }
        let at_top = |a: Option<Real>| a.is_some_and(|v| (v - top).abs() <= 1e-6);
        if !(at_top(axis[1]) && at_top(axis[3])) {
            return Err(format!(
                "a move in a profile keeps the wire at the top of the envelopes, where the programs expect and leave it: give {v1}{top} {v2}{top} (with {h1} and {h2} inside the envelopes)"
            ));
        }
    }
    Ok(())
}

fn words_text<'a>(words: &'a [Word], letter: char) -> &'a str {
    words
        .iter()
        .find(|w| w.letter == letter)
        .map(|w| w.text)
        .unwrap_or("")
}

#[cfg(test)]
mod tests {
    use super::*;

    const ENV: Envelope = Envelope {
        x_min_mm: 0.0,
        x_max_mm: 1000.0,
        y_min_mm: 0.0,
        y_max_mm: 600.0,
    };

    fn run(place: Place, line: &str) -> Result<(), String> {
        let m = Machine {
            axes: ['X', 'Y', 'U', 'V'],
            first: &ENV,
            second: &ENV,
        };
        check(place, line, &m, &mut State::default())
    }

    #[test]
    fn blocks_a_shop_writes_are_read() {
        for l in [
            "G21 G90 G17 G40 G49 G80",
            "G64 P0.01",
            "(a comment) G21 ; and another",
            "N10 G0 X0 Y600 U0 V600",
            "G4 P2",
            "M0",
        ] {
            run(Place::Header, l).unwrap_or_else(|e| panic!("{l}: {e}"));
        }
        for l in ["M3 S60", "M8", "M68 E0 Q55.5", "M64 P1", "M101"] {
            run(Place::WireOn, l).unwrap_or_else(|e| panic!("{l}: {e}"));
        }
        for l in ["M5", "M9", "M68 E0 Q0", "M65 P1"] {
            run(Place::WireOff, l).unwrap_or_else(|e| panic!("{l}: {e}"));
        }
        run(Place::Footer, "M2").unwrap();
    }

    #[test]
    fn blocks_that_cannot_run_are_refused() {
        for (place, l, says) in [
            (Place::Header, "G20", "G21"),
            (Place::Header, "G91", "G90"),
            (Place::Header, "M30", "footer"),
            (Place::Header, "G0 X2000 Y600 U0 V600", "envelope"),
            (Place::Header, "G0 X0 Y0 U0 V0", "V600"),
            (Place::Header, "G0 X0 U0", "V600"),
            (Place::Header, "X0 Y600 U0 V600", "G0"),
            (Place::Header, "G0 X0 Y600 Z0 V600", "not an axis"),
            (Place::Header, "G1 X0 Y600 U0 V600 F100", "G0"),
            (Place::Header, "G2 X0 Y600", "not read"),
            (Place::Header, "#1=5", "parameters"),
            (Place::Header, "G21 (open", "`)`"),
            (Place::Header, "G4", "P"),
            (Place::Header, "M6", "not read"),
            (Place::Header, "G21 X", "number"),
            (Place::Header, "S1 S2", "two"),
            (Place::WireOn, "M5", "switches off"),
            (Place::WireOn, "G0 X0 Y600 U0 V600", "no G code"),
            (Place::WireOn, "M3 M8", "one M code"),
            (Place::WireOff, "M3 S60", "switches on"),
            (Place::WireOff, "(nothing)", "switches nothing"),
        ] {
            let e = run(place, l).expect_err(l);
            assert!(e.contains(says), "{l}: {e}");
        }
        let long = format!("G21 ({})", "x".repeat(60_000));
        assert!(
            run(Place::Header, &long)
                .unwrap_err()
                .contains("at most 200")
        );
        let m = Machine {
            axes: ['X', 'Y', 'U', 'V'],
            first: &ENV,
            second: &ENV,
        };
        let mut s = State::default();
        check(Place::Footer, "M2", &m, &mut s).unwrap();
        assert!(
            check(Place::Footer, "M5", &m, &mut s)
                .unwrap_err()
                .contains("program end")
        );
    }
}
