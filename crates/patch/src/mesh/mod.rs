//! Welded triangle meshes of patches ([`Mesh`], built by [`tessellate_uniform`] and
//! [`tessellate_adaptive`]), and writing them as Wavefront OBJ ([`write_obj`]) and PLY
//! ([`write_ply`]).
//!
//! # Welded positions, per-patch attributes
//! A vertex on an edge shared by two patches, or at a collapsed pole, is one point of the
//! surface but has a different (u, v) — and across a crease a different normal — in each
//! patch that touches it. A [`Mesh`] therefore keeps two vertex lists: *positions*, welded
//! (each distinct position once, so triangles on both sides of a shared edge share indices),
//! and *attributes* ((u, v) and normal), one per vertex of one patch. Each triangle corner
//! indexes both. OBJ stores exactly this (`v` welded, `vt`/`vn` per patch); PLY has one
//! vertex list and writes one vertex per attribute (see [`write_ply`]).
//!
//! [`tessellate_uniform`]: crate::tessellate_uniform
//! [`tessellate_adaptive`]: crate::tessellate_adaptive

mod obj;
mod ply;
#[cfg(test)]
mod tests;
mod weld;

use std::io;

use glam::{DVec2, DVec3};

use crate::BezierPatch;

pub use obj::write_obj;
pub(crate) use obj::write_positions;
pub use ply::{PlyEncoding, write_ply};
pub(crate) use weld::Welder;

/// A triangle mesh tessellating a set of patches.
///
/// Positions are welded (each distinct position once), so triangles on both sides of a
/// shared edge share vertex indices. Parameters and normals belong to one patch and are not
/// welded: a vertex on a shared edge, or at a collapsed pole, has a different (u, v) (and
/// possibly normal) in each patch that touches it. They are indexed separately, per
/// triangle corner, as in the OBJ format.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Distinct vertex positions (`-0.0` stored as `0.0`).
    pub positions: Vec<DVec3>,
    /// Triangles as indices into `positions`, counter-clockwise in (u, v), so that the
    /// geometric normal (p₁ − p₀) × (p₂ − p₀) points like ∂S/∂u × ∂S/∂v.
    pub triangles: Vec<[u32; 3]>,
    /// The 0-based index of the patch each triangle tessellates.
    pub triangle_patch: Vec<u32>,
    /// Per triangle, its corners as indices into `uvs` and `normals`.
    pub triangle_attributes: Vec<[u32; 3]>,
    /// (u, v) on the triangle's patch.
    pub uvs: Vec<DVec2>,
    /// Unit normals from [`BezierPatch::normal`] at the `uvs` (finite at collapsed poles).
    pub normals: Vec<DVec3>,
    /// Per patch, a certified bound on the distance between the patch and its triangles, in
    /// model units (see the tessellation's documentation).
    pub chord_error_bound: Vec<f64>,
}

/// One patch's triangles before welding, as [`Mesh::append`] takes them: vertices with
/// their (u, v), and triangles as indices into them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PatchTriangles<'a> {
    pub patch: &'a BezierPatch,
    /// The patch's 0-based index in the model.
    pub index: u32,
    pub positions: &'a [DVec3],
    pub uvs: &'a [DVec2],
    pub triangles: &'a [[u32; 3]],
    pub chord_error_bound: f64,
}

impl Mesh {
    /// The three corner positions of triangle `triangle`.
    pub fn triangle_positions(&self, triangle: usize) -> [DVec3; 3] {
        self.triangles[triangle].map(|i| self.positions[i as usize])
    }

    /// (u, v) on the triangle's patch at barycentric coordinates `b` of triangle `triangle`.
    pub fn uv_at(&self, triangle: usize, b: [f64; 3]) -> DVec2 {
        let [a0, a1, a2] = self.triangle_attributes[triangle].map(|i| self.uvs[i as usize]);
        b[0] * a0 + b[1] * a1 + b[2] * a2
    }

    /// Heap bytes held by the mesh.
    pub fn bytes(&self) -> usize {
        size_of::<Self>()
            + self.positions.capacity() * size_of::<DVec3>()
            + self.triangles.capacity() * size_of::<[u32; 3]>()
            + self.triangle_patch.capacity() * size_of::<u32>()
            + self.triangle_attributes.capacity() * size_of::<[u32; 3]>()
            + self.uvs.capacity() * size_of::<DVec2>()
            + self.normals.capacity() * size_of::<DVec3>()
            + self.chord_error_bound.capacity() * size_of::<f64>()
    }

    /// Removes the positions and attributes that no triangle uses (the extra (u, v) of a
    /// collapsed pole whose triangles were dropped, the vertices of a patch collapsed to a
    /// point), keeping the order of the rest. Triangles, patches and bounds are unchanged.
    pub fn remove_unused(&mut self) {
        let positions = used(self.positions.len(), &self.triangles);
        let attributes = used(self.uvs.len(), &self.triangle_attributes);
        self.positions = keep(&self.positions, &positions);
        self.uvs = keep(&self.uvs, &attributes);
        self.normals = keep(&self.normals, &attributes);
        for t in &mut self.triangles {
            *t = t.map(|i| positions[i as usize]);
        }
        for t in &mut self.triangle_attributes {
            *t = t.map(|i| attributes[i as usize]);
        }
    }
}

impl Mesh {
    /// `Ok` if the lists agree in length, every index is in range and every number is
    /// finite: what the writers need to produce a file that readers accept.
    fn check_writable(&self) -> io::Result<()> {
        let invalid = |what: &str| Err(io::Error::new(io::ErrorKind::InvalidInput, what));
        let triangles = self.triangles.len();
        if self.triangle_patch.len() != triangles || self.triangle_attributes.len() != triangles {
            return invalid("the mesh's per-triangle lists differ in length");
        }
        if self.uvs.len() != self.normals.len() {
            return invalid("the mesh has different numbers of (u, v) and normals");
        }
        let in_range =
            |list: &[[u32; 3]], len: usize| list.iter().flatten().all(|&i| (i as usize) < len);
        if !in_range(&self.triangles, self.positions.len())
            || !in_range(&self.triangle_attributes, self.uvs.len())
        {
            return invalid("a triangle of the mesh indexes past its vertices");
        }
        let finite = self.positions.iter().all(|p| p.is_finite())
            && self.normals.iter().all(|n| n.is_finite())
            && self.uvs.iter().all(|uv| uv.is_finite());
        if !finite {
            return invalid("the mesh has a NaN or infinite coordinate");
        }
        Ok(())
    }
}

/// Marks an unused vertex in the renumbering of [`used`].
const UNUSED: u32 = u32::MAX;

/// For each of `count` vertices, its new index among the vertices `triangles` use (in the
/// old order), or [`UNUSED`].
fn used(count: usize, triangles: &[[u32; 3]]) -> Vec<u32> {
    let mut new_index = vec![UNUSED; count];
    for t in triangles {
        for &i in t {
            new_index[i as usize] = 0;
        }
    }
    for (next, slot) in new_index
        .iter_mut()
        .filter(|slot| **slot != UNUSED)
        .enumerate()
    {
        *slot = next as u32;
    }
    new_index
}

/// The values whose renumbering is not [`UNUSED`].
fn keep<T: Copy>(values: &[T], new_index: &[u32]) -> Vec<T> {
    values
        .iter()
        .zip(new_index)
        .filter(|(_, i)| **i != UNUSED)
        .map(|(v, _)| *v)
        .collect()
}
