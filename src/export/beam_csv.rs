//! Node list and beam cut list (`nodes.csv`, `beams.csv`): a header row, one row per part.
//!
//! Coordinates, lengths and angles are written with full `f64` precision (the shortest text
//! that reads back to the same number), so anyone recomputing a beam from the node rows gets
//! the same figures.

use super::csv::NOT_FOR_FABRICATION;
use crate::fabricate::BeamLayout;

/// Columns of `nodes.csv` (design reference section 7).
pub const NODE_COLUMNS: [&str; 9] = [
    "id", "vertex", "x_mm", "y_mm", "z_mm", "axis_x", "axis_y", "axis_z", "valence",
];

/// Columns of `beams.csv` (design reference section 7).
pub const BEAM_COLUMNS: [&str; 13] = [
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
];

/// A CSV writer over a buffer that starts with the not-for-fabrication line when needed.
fn writer(for_fabrication: bool) -> csv::Writer<Vec<u8>> {
    let mut out = Vec::new();
    if !for_fabrication {
        out.extend_from_slice(NOT_FOR_FABRICATION.as_bytes());
        out.push(b'\n');
    }
    csv::Writer::from_writer(out)
}

/// The node list: one row per node, in vertex order.
pub fn nodes_csv(layout: &BeamLayout, for_fabrication: bool) -> Vec<u8> {
    let mut w = writer(for_fabrication);
    // Writing into a Vec cannot fail.
    let _ = w.write_record(NODE_COLUMNS);
    for n in &layout.nodes {
        let _ = w.write_record([
            n.id.clone(),
            n.vertex.to_string(),
            n.position.x.to_string(),
            n.position.y.to_string(),
            n.position.z.to_string(),
            n.axis.x.to_string(),
            n.axis.y.to_string(),
            n.axis.z.to_string(),
            n.valence.to_string(),
        ]);
    }
    w.into_inner().unwrap_or_default()
}

/// The beam cut list: one row per beam, in beam order; angles in degrees.
pub fn beams_csv(layout: &BeamLayout, for_fabrication: bool) -> Vec<u8> {
    let mut w = writer(for_fabrication);
    let _ = w.write_record(BEAM_COLUMNS);
    let section = layout.settings.section();
    let node = |v: usize| {
        layout
            .nodes
            .get(v)
            .map(|n| n.id.clone())
            .unwrap_or_default()
    };
    for b in &layout.beams {
        let _ = w.write_record([
            b.id.clone(),
            node(b.start),
            node(b.end),
            b.length.to_string(),
            b.cut_length.to_string(),
            section.clone(),
            b.start_axis_angle.to_degrees().to_string(),
            b.end_axis_angle.to_degrees().to_string(),
            b.start_miter.to_degrees().to_string(),
            b.end_miter.to_degrees().to_string(),
            b.twist.to_degrees().to_string(),
            b.start_setback.to_string(),
            b.end_setback.to_string(),
        ]);
    }
    w.into_inner().unwrap_or_default()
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
        let mut r = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .from_reader(bytes);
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
        let (bh, beams) = parse(&beams_csv(&layout, true));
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
        let deg_close = |a: Real, b: Real| (a - b).abs() < 1e-4;
        let (lo, hi) = settings.face_offsets();
        for r in &beams {
            let (vi, ai) = by_id[&r[1]];
            let (vj, aj) = by_id[&r[2]];
            assert_eq!(&r[5], "120x60");
            let length = (vj - vi).norm();
            assert!((num(r, &bh, "length_mm") - length).abs() <= 1e-6 * length);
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
            assert!((num(r, &bh, "cut_length_mm") - cut).abs() <= 1e-6 * cut);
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
        assert_eq!(lines.next(), Some("N-0,0,5000,0,0,1,0,0,2"));
        let (h, rows) = parse(text.as_bytes());
        assert_eq!(rows.len(), 12);
        assert_eq!(num(&rows[4], &h, "valence"), 3.0);
        assert_eq!(num(&rows[5], &h, "valence"), 4.0);
        for (r, n) in rows.iter().zip(&layout.nodes) {
            assert_eq!(num(r, &h, "x_mm"), n.position.x);
            assert_eq!(num(r, &h, "axis_y"), n.axis.y);
        }
        for bytes in [nodes_csv(&layout, false), beams_csv(&layout, false)] {
            let text = String::from_utf8(bytes).unwrap();
            assert_eq!(text.lines().next(), Some(NOT_FOR_FABRICATION));
            assert!(!parse(text.as_bytes()).1.is_empty());
        }
        assert!(
            !String::from_utf8(beams_csv(&layout, true))
                .unwrap()
                .contains('#')
        );
    }
}
