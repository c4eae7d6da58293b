//! Writing a [`Mesh`] as Wavefront OBJ text.

use std::io::{self, BufWriter, Write};

use glam::DVec3;

use super::Mesh;
use crate::float::Shortest;

/// Writes `mesh` as Wavefront OBJ text:
///
/// - `v x y z` — the welded positions: a vertex on an edge that neighbouring patches share
///   is written once, and the triangles on both sides use the same `v` index;
/// - `vt u v` and `vn x y z` — per vertex of one patch, its (u, v) on that patch and the
///   patch's unit normal there, both at the same index (so a face corner is `p/a/a`);
/// - `g patch_K` — the triangles that follow tessellate patch K, the 0-based index of the
///   patch in the model (as in the renderer's `id` channel; `info` numbers from 1);
/// - `f` — triangles, counter-clockwise seen from the side ∂S/∂u × ∂S/∂v points to.
///
/// Coordinates are printed in the shortest decimal form that parses back to the same f64,
/// so positions read back bit for bit (and welded positions stay equal). Writes everything
/// the mesh holds, used or not ([`Mesh::remove_unused`] first for a compact file).
///
/// Refuses (with [`io::ErrorKind::InvalidInput`], before writing anything) a mesh whose
/// lists disagree in length, whose indices are out of range, or which holds a NaN or ∞.
pub fn write_obj(mesh: &Mesh, out: &mut impl Write) -> io::Result<()> {
    mesh.check_writable()?;
    let mut out = BufWriter::new(out);
    writeln!(
        out,
        "# {} positions, {} (u, v) and normals, {} triangles",
        mesh.positions.len(),
        mesh.uvs.len(),
        mesh.triangles.len()
    )?;
    writeln!(
        out,
        "# v: welded positions, shared by the patches that meet there"
    )?;
    writeln!(
        out,
        "# vt, vn: (u, v) and unit normal on one patch, one index for both"
    )?;
    writeln!(
        out,
        "# g patch_K: triangles of patch K (0-based, in model order)"
    )?;
    write_positions(&mut out, &mesh.positions)?;
    for uv in &mesh.uvs {
        writeln!(out, "vt {} {}", Shortest(uv.x), Shortest(uv.y))?;
    }
    for n in &mesh.normals {
        writeln!(
            out,
            "vn {} {} {}",
            Shortest(n.x),
            Shortest(n.y),
            Shortest(n.z)
        )?;
    }
    let mut group = None;
    for (t, corners) in mesh.triangles.iter().enumerate() {
        let patch = mesh.triangle_patch[t];
        if group != Some(patch) {
            writeln!(out, "g patch_{patch}")?;
            group = Some(patch);
        }
        // OBJ indices are 1-based; u64 so that u32::MAX + 1 cannot overflow.
        let [a, b, c] = corners.map(|i| u64::from(i) + 1);
        let [ta, tb, tc] = mesh.triangle_attributes[t].map(|i| u64::from(i) + 1);
        writeln!(out, "f {a}/{ta}/{ta} {b}/{tb}/{tb} {c}/{tc}/{tc}")?;
    }
    out.flush()
}

/// One `v x y z` line per position, in the shortest decimal form that reads back bit for
/// bit: the vertices of a mesh and the control points of OBJ Bézier surfaces alike.
pub(crate) fn write_positions(out: &mut impl Write, positions: &[DVec3]) -> io::Result<()> {
    for p in positions {
        writeln!(
            out,
            "v {} {} {}",
            Shortest(p.x),
            Shortest(p.y),
            Shortest(p.z)
        )?;
    }
    Ok(())
}
