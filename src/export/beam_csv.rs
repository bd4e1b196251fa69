//! Node list, beam cut list, beam groups and tonnage (`nodes.csv`, `beams.csv`,
//! `beam_groups.csv`, `tonnage.csv`): a header row, one row per part.
//!
//! Numbers are rounded to the shop precision (`docs/beams.md`): lengths and coordinates to
//! 0.01 mm, angles to 0.001°, unit vectors to 1e-6, weights to 0.001 kg. `report.json` keeps
//! the figures at full precision.

use super::marking::Marking;
use crate::fabricate::beams::BeamGroup;
use crate::fabricate::{BeamLayout, Panel};
use crate::math::Real;

/// Columns of `nodes.csv` (design reference section 7).
pub const NODE_COLUMNS: [&str; 9] = [
    "id", "vertex", "x_mm", "y_mm", "z_mm", "axis_x", "axis_y", "axis_z", "valence",
];

/// Columns of `beams.csv`: those of the design reference section 7, then the shop columns.
pub const BEAM_COLUMNS: [&str; 22] = [
    "id",
    "node_start",
    "node_end",
    "length_mm",
    "cut_length_mm",
    "section",
    "start_axis_angle_deg",
    "end_axis_angle_deg",
    "start_miter_deg",
    "end_miter_deg",
    "twist_deg",
    "start_setback_mm",
    "end_setback_mm",
    "nc1_length_mm",
    "profile",
    "steel_grade",
    "weight_kg",
    "up_x",
    "up_y",
    "up_z",
    "group",
    "group_start_node",
];

/// Columns of `beam_groups.csv`.
pub const GROUP_COLUMNS: [&str; 11] = [
    "group",
    "quantity",
    "profile",
    "steel_grade",
    "nc1_length_mm",
    "cut_length_mm",
    "start_miter_deg",
    "end_miter_deg",
    "weight_each_kg",
    "weight_kg",
    "beams",
];

/// Columns of `tonnage.csv`.
pub const TONNAGE_COLUMNS: [&str; 7] = [
    "item",
    "designation",
    "material",
    "pieces",
    "length_m",
    "area_m2",
    "weight_kg",
];

/// A length (mm) at the shop precision, 0.01 mm.
pub fn mm(x: Real) -> String {
    clean(format!("{x:.2}"))
}

/// An angle (radians in, degrees out) at the shop precision, 0.001°.
pub fn deg(x: Real) -> String {
    clean(format!("{:.3}", x.to_degrees()))
}

/// A unit-vector component to 1e-6.
fn unit(x: Real) -> String {
    clean(format!("{x:.6}"))
}

/// A weight (kg) to 0.001 kg: a light piece (a 3 kg stub) still within 0.02 % of its weight.
fn kg(x: Real) -> String {
    clean(format!("{x:.3}"))
}

/// `-0.00` and the like written without the sign.
fn clean(cell: String) -> String {
    if cell.starts_with('-') && cell[1..].chars().all(|c| c == '0' || c == '.') {
        cell[1..].to_string()
    } else {
        cell
    }
}

/// A CSV writer over a buffer.
fn writer() -> csv::Writer<Vec<u8>> {
    csv::Writer::from_writer(Vec::new())
}

/// The written file, with the status column when not `for_fabrication` ([`Marking::csv`]).
fn finish(w: csv::Writer<Vec<u8>>, for_fabrication: bool) -> Vec<u8> {
    Marking::of(for_fabrication).csv(w.into_inner().unwrap_or_default())
}

/// The node list: one row per node, in vertex order.
pub fn nodes_csv(layout: &BeamLayout, for_fabrication: bool) -> Vec<u8> {
    let mut w = writer();
    // Writing into a Vec cannot fail.
    let _ = w.write_record(NODE_COLUMNS);
    for n in &layout.nodes {
        let _ = w.write_record([
            n.id.clone(),
            n.vertex.to_string(),
            mm(n.position.x),
            mm(n.position.y),
            mm(n.position.z),
            unit(n.axis.x),
            unit(n.axis.y),
            unit(n.axis.z),
            n.valence.to_string(),
        ]);
    }
    finish(w, for_fabrication)
}

/// Group mark and "reversed" flag of every beam, in beam order.
fn group_of(layout: &BeamLayout, groups: &[BeamGroup]) -> Vec<(String, bool)> {
    let mut of = vec![(String::new(), false); layout.beams.len()];
    for g in groups {
        for (&k, &r) in g.beams.iter().zip(&g.reversed) {
            of[k] = (g.mark.clone(), r);
        }
    }
    of
}

/// The beam cut list: one row per beam, in beam order; angles in degrees.
pub fn beams_csv(layout: &BeamLayout, groups: &[BeamGroup], for_fabrication: bool) -> Vec<u8> {
    let mut w = writer();
    let _ = w.write_record(BEAM_COLUMNS);
    let s = &layout.settings;
    let (section, profile) = (s.section(), s.profile());
    let grade = s.steel_grade.trim().to_string();
    let node = |v: usize| {
        layout
            .nodes
            .get(v)
            .map(|n| n.id.clone())
            .unwrap_or_default()
    };
    let of = group_of(layout, groups);
    for (b, (group, reversed)) in layout.beams.iter().zip(of) {
        let _ = w.write_record([
            b.id.clone(),
            node(b.start),
            node(b.end),
            mm(b.length),
            mm(b.cut_length),
            section.clone(),
            deg(b.start_axis_angle),
            deg(b.end_axis_angle),
            deg(b.start_miter),
            deg(b.end_miter),
            deg(b.twist),
            mm(b.start_setback),
            mm(b.end_setback),
            mm(b.overall_length),
            profile.clone(),
            grade.clone(),
            kg(b.weight_kg(s)),
            unit(b.up.x),
            unit(b.up.y),
            unit(b.up.z),
            group,
            node(if reversed { b.end } else { b.start }),
        ]);
    }
    finish(w, for_fabrication)
}

/// The beam groups: one row per group of identical beams, with its quantity and beams.
pub fn beam_groups_csv(
    layout: &BeamLayout,
    groups: &[BeamGroup],
    for_fabrication: bool,
) -> Vec<u8> {
    let mut w = writer();
    let _ = w.write_record(GROUP_COLUMNS);
    let s = &layout.settings;
    for g in groups {
        let b = &layout.beams[g.beams[0]];
        let each = b.weight_kg(s);
        let ids: Vec<&str> = g
            .beams
            .iter()
            .map(|&k| layout.beams[k].id.as_str())
            .collect();
        let _ = w.write_record([
            g.mark.clone(),
            g.beams.len().to_string(),
            s.profile(),
            s.steel_grade.trim().to_string(),
            mm(b.overall_length),
            mm(b.cut_length),
            deg(b.start_miter),
            deg(b.end_miter),
            kg(each),
            kg(g.beams.iter().map(|&k| layout.beams[k].weight_kg(s)).sum()),
            ids.join(" "),
        ]);
    }
    finish(w, for_fabrication)
}

/// What the steel of a layout weighs: beams by profile, web plates by thickness, in total.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tonnage {
    /// Beams as cut, kg.
    pub beams_kg: Real,
    /// Total length of the beams' centre lines, m.
    pub beams_m: Real,
    /// Web plates, kg.
    pub webs_kg: Real,
    /// Total area of the web plates, m².
    pub webs_m2: Real,
}

impl Tonnage {
    /// Beams and (when given) web plates of a layout.
    pub fn of(layout: &BeamLayout, webs: Option<&[Panel]>) -> Tonnage {
        let s = &layout.settings;
        let webs_m2 = webs.map_or(0.0, |w| w.iter().map(|p| p.area).sum::<Real>() * 1e-6);
        Tonnage {
            beams_kg: layout.weight_kg(),
            beams_m: layout
                .beams
                .iter()
                .map(|b| b.centreline_length(s))
                .sum::<Real>()
                * 1e-3,
            webs_kg: webs_m2 * s.web_thickness * 1e-3 * crate::fabricate::beams::STEEL_DENSITY,
            webs_m2,
        }
    }

    /// Beams and web plates, kg.
    pub fn total_kg(&self) -> Real {
        self.beams_kg + self.webs_kg
    }
}

/// The tonnage summary: a row for the beams, one for the web plates (when made) and the total.
pub fn tonnage_csv(layout: &BeamLayout, webs: Option<&[Panel]>, for_fabrication: bool) -> Vec<u8> {
    let mut w = writer();
    let _ = w.write_record(TONNAGE_COLUMNS);
    let s = &layout.settings;
    let t = Tonnage::of(layout, webs);
    let _ = w.write_record([
        "beams".to_string(),
        s.profile(),
        s.steel_grade.trim().to_string(),
        layout.beams.len().to_string(),
        format!("{:.3}", t.beams_m),
        String::new(),
        kg(t.beams_kg),
    ]);
    if let Some(webs) = webs {
        let _ = w.write_record([
            "web plates".to_string(),
            format!("PL {}", s.web_thickness),
            s.web_material.trim().to_string(),
            webs.len().to_string(),
            String::new(),
            format!("{:.3}", t.webs_m2),
            kg(t.webs_kg),
        ]);
    }
    let _ = w.write_record([
        "total".to_string(),
        String::new(),
        String::new(),
        (layout.beams.len() + webs.map_or(0, |w| w.len())).to_string(),
        String::new(),
        String::new(),
        kg(t.total_kg()),
    ]);
    finish(w, for_fabrication)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fabricate::beams::tests::cylinder;
    use crate::fabricate::{BeamSettings, layout_beams};
    use crate::math::{Real, Vec3};
    use crate::mesh::PolyMesh;
    use crate::quality::{beam_twist, node_axis_angle};
    use std::collections::HashMap;

    /// A jittered, curved 5 × 6 grid with tilted axes: every beam has its own twist and miters.
    fn irregular() -> (PolyMesh, Vec<Vec3>) {
        let m = PolyMesh::from_grid(5, 6, |r, c| {
            let (x, y) = (c as Real * 900.0, r as Real * 700.0);
            let wobble = ((r * 7 + c * 3) % 5) as Real * 37.0;
            Vec3::new(x + wobble, y - 0.5 * wobble, 0.0002 * x * y + 0.3 * wobble)
        });
        let axes = m
            .vertices
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let tilt = ((k * 11) % 7) as Real * 0.03;
                Vec3::new(-0.0002 * p.y + tilt, -0.0002 * p.x - 0.5 * tilt, 1.0).normalize()
            })
            .collect();
        (m, axes)
    }

    fn parse(bytes: &[u8]) -> (Vec<String>, Vec<csv::StringRecord>) {
        let mut r = csv::ReaderBuilder::new().from_reader(bytes);
        let header = r.headers().unwrap().iter().map(str::to_string).collect();
        let rows = r.records().map(|x| x.unwrap()).collect();
        (header, rows)
    }

    fn num(r: &csv::StringRecord, header: &[String], col: &str) -> Real {
        let k = header.iter().position(|h| h == col).unwrap();
        r[k].parse().unwrap()
    }

    #[test]
    fn beams_recomputed_from_node_rows_match() {
        let (m, axes) = irregular();
        let settings = BeamSettings {
            clearance: 15.0,
            ..Default::default()
        };
        let layout = layout_beams(&m, &axes, &settings).unwrap();
        assert!(layout.beams.iter().any(|b| b.twist > 0.01));
        assert!(layout.beams.iter().any(|b| b.start_miter.abs() > 0.05));
        let (nh, nodes) = parse(&nodes_csv(&layout, true));
        let groups = layout.groups();
        let (bh, beams) = parse(&beams_csv(&layout, &groups, true));
        assert_eq!(nh, NODE_COLUMNS);
        assert_eq!(bh, BEAM_COLUMNS);
        assert_eq!(nodes.len(), m.vertices.len());
        assert_eq!(beams.len(), m.edges().len());
        let by_id: HashMap<String, (Vec3, Vec3)> = nodes
            .iter()
            .map(|r| {
                let p = Vec3::new(
                    num(r, &nh, "x_mm"),
                    num(r, &nh, "y_mm"),
                    num(r, &nh, "z_mm"),
                );
                let a = Vec3::new(
                    num(r, &nh, "axis_x"),
                    num(r, &nh, "axis_y"),
                    num(r, &nh, "axis_z"),
                );
                (r[0].to_string(), (p, a))
            })
            .collect();
        // Written at the shop precision: within half a step of the value recomputed from the
        // node rows, themselves rounded to 0.01 mm and 1e-6 (a few thousandths of a degree).
        let deg_close = |a: Real, b: Real| (a - b).abs() < 0.003;
        let mm_close = |a: Real, b: Real| (a - b).abs() < 0.02;
        let (lo, hi) = settings.face_offsets();
        for r in &beams {
            let (vi, ai) = by_id[&r[1]];
            let (vj, aj) = by_id[&r[2]];
            assert_eq!(&r[5], "120x60");
            let length = (vj - vi).norm();
            assert!(mm_close(num(r, &bh, "length_mm"), length));
            let start = node_axis_angle(&vi, &vj, &ai).to_degrees();
            let end = node_axis_angle(&vj, &vi, &aj).to_degrees();
            let twist = beam_twist(&vi, &vj, &ai, &aj).to_degrees();
            assert!(deg_close(num(r, &bh, "start_axis_angle_deg"), start));
            assert!(deg_close(num(r, &bh, "end_axis_angle_deg"), end));
            assert!(deg_close(num(r, &bh, "twist_deg"), twist));
            // Miters and cut length as docs/beams.md defines them, from the node rows alone.
            let t = (vj - vi) / length;
            let (mut ni, mut nj) = (t.cross(&ai).normalize(), t.cross(&aj).normalize());
            if ni.dot(&nj) < 0.0 {
                nj = -nj;
            }
            ni = (ni + nj).normalize();
            let up = ni.cross(&t);
            let mi = (ai.dot(&t) / ai.dot(&up)).atan();
            let mj = (-aj.dot(&t) / aj.dot(&up)).atan();
            assert!(deg_close(num(r, &bh, "start_miter_deg"), mi.to_degrees()));
            assert!(deg_close(num(r, &bh, "end_miter_deg"), mj.to_degrees()));
            // Each end set back at least the clearance; the cuts sit at the written setbacks.
            let (si, sj) = (
                num(r, &bh, "start_setback_mm"),
                num(r, &bh, "end_setback_mm"),
            );
            assert!(si >= settings.clearance && sj >= settings.clearance);
            let edge = |u: Real| length - si - sj - u * (mi.tan() + mj.tan());
            let cut = edge(lo).max(edge(hi));
            assert!(mm_close(num(r, &bh, "cut_length_mm"), cut));
            // The stock (NC1) length: from the first to the last point of the part.
            let first = (si + lo * mi.tan()).min(si + hi * mi.tan());
            let last = (length - sj - lo * mj.tan()).max(length - sj - hi * mj.tan());
            assert!(mm_close(num(r, &bh, "nc1_length_mm"), last - first));
            assert!(num(r, &bh, "nc1_length_mm") >= num(r, &bh, "cut_length_mm"));
            // Weight: steel area × centre-line length, 0.001 kg.
            let centre = edge(0.5 * (lo + hi));
            let kg = settings.weight_per_m() * centre * 1e-3;
            assert!((num(r, &bh, "weight_kg") - kg).abs() <= 0.0006);
            assert_eq!(&r[14], "RHS 120x60x5");
            assert_eq!(&r[15], "S355");
        }
    }

    #[test]
    fn node_rows_and_fabrication_mark() {
        let (m, axes) = cylinder(2, 3, 5000.0, 1000.0, 30.0);
        let layout = layout_beams(&m, &axes, &BeamSettings::default()).unwrap();
        let text = String::from_utf8(nodes_csv(&layout, true)).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("id,vertex,x_mm,y_mm,z_mm,axis_x,axis_y,axis_z,valence")
        );
        assert_eq!(
            lines.next(),
            Some("N-0,0,5000.00,0.00,0.00,1.000000,0.000000,0.000000,2")
        );
        let (h, rows) = parse(text.as_bytes());
        assert_eq!(rows.len(), 12);
        assert_eq!(num(&rows[4], &h, "valence"), 3.0);
        assert_eq!(num(&rows[5], &h, "valence"), 4.0);
        for (r, n) in rows.iter().zip(&layout.nodes) {
            assert!((num(r, &h, "x_mm") - n.position.x).abs() <= 0.005);
            assert!((num(r, &h, "axis_y") - n.axis.y).abs() <= 5e-7);
        }
        let groups = layout.groups();
        for bytes in [
            nodes_csv(&layout, false),
            beams_csv(&layout, &groups, false),
            beam_groups_csv(&layout, &groups, false),
            tonnage_csv(&layout, None, false),
        ] {
            let text = String::from_utf8(bytes).unwrap();
            let (h, rows) = parse(text.as_bytes());
            assert_eq!(h[0], crate::export::marking::CSV_COLUMN);
            assert!(!rows.is_empty());
            assert!(
                rows.iter()
                    .all(|r| &r[0] == crate::export::marking::NOT_FOR_FABRICATION)
            );
        }
        assert!(
            !String::from_utf8(beams_csv(&layout, &groups, true))
                .unwrap()
                .contains("FABRICATION")
        );
    }

    #[test]
    fn identical_beams_are_grouped_and_weighed() {
        // A torsion-free cylinder: every beam around is the same part, every beam up too.
        let (m, axes) = cylinder(2, 3, 5000.0, 1000.0, 30.0);
        let layout = layout_beams(&m, &axes, &BeamSettings::default()).unwrap();
        let groups = layout.groups();
        assert!(groups.len() < layout.beams.len());
        let (gh, rows) = parse(&beam_groups_csv(&layout, &groups, true));
        assert_eq!(gh, GROUP_COLUMNS);
        let quantity: Real = rows.iter().map(|r| num(r, &gh, "quantity")).sum();
        assert_eq!(quantity as usize, layout.beams.len());
        // Every beam in exactly one group, and its row names it.
        let (bh, beams) = parse(&beams_csv(&layout, &groups, true));
        let group_col = bh.iter().position(|h| h == "group").unwrap();
        for g in &rows {
            let ids: Vec<&str> = g[10].split(' ').collect();
            assert_eq!(ids.len() as Real, num(g, &gh, "quantity"));
            for id in ids {
                let b = beams.iter().find(|b| &b[0] == id).unwrap();
                assert_eq!(&b[group_col], &g[0]);
                assert_eq!(num(b, &bh, "nc1_length_mm"), num(g, &gh, "nc1_length_mm"));
            }
        }
        // The tonnage is the sum of the pieces.
        let (th, t) = parse(&tonnage_csv(&layout, None, true));
        assert_eq!(th, TONNAGE_COLUMNS);
        let pieces: Real = beams.iter().map(|b| num(b, &bh, "weight_kg")).sum();
        assert!((num(&t[0], &th, "weight_kg") - pieces).abs() <= 0.001 * beams.len() as Real);
        assert_eq!(&t[1][0], "total");
    }
}
