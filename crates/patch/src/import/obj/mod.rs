//! Wavefront OBJ free-form surfaces in the Bézier basis, the form in which the Utah teapot
//! circulates as `.obj`:
//!
//! ```text
//! v 1.4 0.0 2.4                  vertices, 1-based (a negative index counts back from the
//! …                              last vertex defined so far: -1 is the last)
//! cstype bezier
//! deg 3 3                        the degrees in u and v (any, 1 … MAX_DEGREE)
//! surf 0 1 0 1 1 2 3 … 16        the parameter range s0 s1 t0 t1, then the control points
//! parm u 0 1                     u varying fastest, as in `.bpt`; `v/vt/vn` references
//! parm v 0 1                     use their vertex
//! end
//! ```
//!
//! A surface whose `parm u` lists k + 1 values has k Bézier segments in u sharing their
//! boundary points (k·du + 1 points per line), likewise in v; each segment is one patch.
//! Without `parm`, a surface is one patch. The `surf` range must be the whole `parm` range.
//! Refused with an error: rational (`cstype rat …`) and non-Bézier (`bspline`, `cardinal`,
//! `taylor`, `bmatrix`) surfaces, trimming (`trim`, `hole`, `scrv`), indices outside the
//! vertices defined so far. The fourth coordinate `w` of a `v` line only matters to rational
//! surfaces and is ignored. Every other statement (`vt`, `vn`, `f`, `g`, `usemtl`, …) is
//! skipped and counted. `#` starts a comment; a `\` at the end of a line continues it.

use std::io::{self, BufWriter, Write};

use glam::DVec3;

use super::{ImportSummary, ModelError, ModelErrorKind, newell::index_vertices, too_many_patches};
use crate::bpt::records::quote;
use crate::mesh::write_positions;
use crate::{BezierPatch, MAX_DEGREE, MAX_PATCHES};

mod statement;
mod surface;

use statement::{Statement, statements};
use surface::Surface;

/// Parses the Bézier surfaces of an OBJ file (`cstype bezier`, `deg`, `surf … end`), one
/// patch per Bézier segment, control points copied exactly. Rational and non-Bézier
/// surfaces, trimming and partial `surf` ranges are refused; other statements are skipped
/// and counted in `summary`. `source` (usually the file name) starts every error.
pub fn parse_obj(
    text: &str,
    source: &str,
    summary: &mut ImportSummary,
) -> Result<Vec<BezierPatch>, ModelError> {
    let mut reader = Reader {
        source,
        vertices: Vec::new(),
        bezier: false,
        degrees: None,
        surface: None,
        patches: Vec::new(),
    };
    let mut last = None;
    for statement in statements(text, source) {
        let statement = statement?;
        reader.statement(&statement, summary)?;
        last = Some((statement.keyword.line, statement.keyword.column));
    }
    if let Some(surface) = reader.surface {
        let (line, column) = last.unwrap_or((surface.line, surface.column));
        return Err(ModelError::at(
            source,
            line,
            column,
            ModelErrorKind::Unexpected {
                expected: format!("`end` for the surface of line {}", surface.line),
                found: "the end of the file".to_owned(),
            },
        ));
    }
    if reader.patches.is_empty() {
        return Err(ModelError::file(
            source,
            ModelErrorKind::NoPatches {
                expected: "free-form `surf … end` statements with `cstype bezier` (polygon \
                           faces `f` are not read)",
            },
        ));
    }
    Ok(reader.patches)
}

/// The state of reading: vertices so far, the free-form attributes, an open surface.
struct Reader<'a> {
    source: &'a str,
    vertices: Vec<DVec3>,
    /// Whether `cstype bezier` is in effect.
    bezier: bool,
    /// The last `deg` statement's degrees (v is `None` for a curve's `deg`).
    degrees: Option<(usize, Option<usize>)>,
    /// The surface between `surf` and `end`.
    surface: Option<Surface>,
    patches: Vec<BezierPatch>,
}

impl Reader<'_> {
    fn statement(
        &mut self,
        statement: &Statement<'_>,
        summary: &mut ImportSummary,
    ) -> Result<(), ModelError> {
        match statement.keyword.text {
            "v" => self.vertex(statement),
            "cstype" => self.cstype(statement),
            "deg" => self.degrees(statement),
            "surf" => self.surf(statement),
            "parm" => {
                let source = self.source;
                self.open_surface(statement)?.parm(statement, source)
            }
            "trim" | "hole" | "scrv" => Err(statement.keyword.error(
                self.source,
                ModelErrorKind::Unsupported {
                    what: format!("`{}`", statement.keyword.text),
                    why: "trimmed surfaces are not converted, expected untrimmed `surf … end`"
                        .to_owned(),
                },
            )),
            "end" => self.end(statement),
            other => {
                summary.skip(other);
                Ok(())
            }
        }
    }

    /// `v x y z [w]`.
    fn vertex(&mut self, statement: &Statement<'_>) -> Result<(), ModelError> {
        let vertex = self.vertices.len() + 1;
        let what = |axis| format!("the {axis} coordinate of vertex {vertex}");
        statement.expect_count(3..=4, "3 or 4 numbers `x y z [w]`", self.source)?;
        let mut xyz = [0.0; 3];
        for (k, axis) in ['x', 'y', 'z'].into_iter().enumerate() {
            xyz[k] = statement.args[k].number(&what(axis), self.source)?;
        }
        statement
            .args
            .get(3)
            .map(|w| w.number("the weight w", self.source))
            .transpose()?;
        self.vertices.push(DVec3::from_array(xyz));
        Ok(())
    }

    /// `cstype bezier`; anything else is refused.
    fn cstype(&mut self, statement: &Statement<'_>) -> Result<(), ModelError> {
        statement.expect_count(1..=2, "`bezier`", self.source)?;
        let words: Vec<&str> = statement.args.iter().map(|a| a.text).collect();
        if words == ["bezier"] {
            self.bezier = true;
            return Ok(());
        }
        let why = if words[0] == "rat" {
            "rational surfaces are not converted (patches here are polynomial), expected \
             `cstype bezier`"
        } else {
            "only Bézier surfaces are converted, expected `cstype bezier`"
        };
        Err(statement.args[0].error(
            self.source,
            ModelErrorKind::Unsupported {
                what: quote(&format!("cstype {}", words.join(" "))),
                why: why.to_owned(),
            },
        ))
    }

    /// `deg du [dv]`, each 1 … MAX_DEGREE.
    fn degrees(&mut self, statement: &Statement<'_>) -> Result<(), ModelError> {
        statement.expect_count(1..=2, "1 or 2 degrees `du [dv]`", self.source)?;
        let mut degrees = [0; 2];
        for (arg, slot) in statement.args.iter().zip(&mut degrees) {
            let degree = arg.integer("a degree", self.source)?;
            if degree == 0 || degree > MAX_DEGREE as i64 {
                return Err(arg.error(
                    self.source,
                    ModelErrorKind::Unexpected {
                        expected: format!("a degree from 1 to MAX_DEGREE = {MAX_DEGREE}"),
                        found: quote(arg.text),
                    },
                ));
            }
            *slot = degree as usize;
        }
        self.degrees = Some((
            degrees[0],
            (statement.args.len() == 2).then_some(degrees[1]),
        ));
        Ok(())
    }

    /// `surf s0 s1 t0 t1 v1 v2 …`: opens a surface.
    fn surf(&mut self, statement: &Statement<'_>) -> Result<(), ModelError> {
        let kind = |expected: &str| ModelErrorKind::Unexpected {
            expected: expected.to_owned(),
            found: "`surf`".to_owned(),
        };
        let keyword = &statement.keyword;
        if let Some(open) = &self.surface {
            let expected = format!("`end` for the surface of line {} first", open.line);
            return Err(keyword.error(self.source, kind(&expected)));
        }
        if !self.bezier {
            return Err(keyword.error(self.source, kind("`cstype bezier` before a surface")));
        }
        let Some((du, Some(dv))) = self.degrees else {
            return Err(keyword.error(self.source, kind("`deg du dv` before a surface")));
        };
        let surface = Surface::open(statement, (du, dv), &self.vertices, self.source)?;
        self.surface = Some(surface);
        Ok(())
    }

    fn open_surface(&mut self, statement: &Statement<'_>) -> Result<&mut Surface, ModelError> {
        let keyword = &statement.keyword;
        self.surface.as_mut().ok_or_else(|| {
            keyword.error(
                self.source,
                ModelErrorKind::Unexpected {
                    expected: "`surf` before a surface body statement".to_owned(),
                    found: quote(keyword.text),
                },
            )
        })
    }

    /// `end`: the open surface's patches.
    fn end(&mut self, statement: &Statement<'_>) -> Result<(), ModelError> {
        let source = self.source;
        let patches = self.open_surface(statement)?.patches(source)?;
        self.surface = None;
        if self.patches.len() + patches.len() > MAX_PATCHES {
            let keyword = &statement.keyword;
            let count = format!("{} + {}", self.patches.len(), patches.len());
            return Err(too_many_patches(
                self.source,
                keyword.line,
                keyword.column,
                &count,
            ));
        }
        self.patches.extend(patches);
        Ok(())
    }
}

/// Writes patches as OBJ Bézier surfaces, one `surf … end` per patch over [0, 1]², such that
/// [`parse_obj`] gives them back bit for bit: bitwise equal positions share one `v`, each
/// coordinate in the shortest decimal that parses back to the same f64.
///
/// Refuses (with [`io::ErrorKind::InvalidInput`], before writing anything) no patches, more
/// than [`MAX_PATCHES`], a degree 0, a NaN or ∞ coordinate.
pub fn write_obj_patches(patches: &[BezierPatch], out: &mut impl Write) -> io::Result<()> {
    super::check_writable(patches, "OBJ", |p| p.degree_u() >= 1 && p.degree_v() >= 1)?;
    let (vertices, indices) = index_vertices(patches);
    let mut out = BufWriter::new(out);
    write_positions(&mut out, &vertices)?;
    writeln!(out, "cstype bezier")?;
    let mut degrees = None;
    let mut first = 0;
    for patch in patches {
        let (m, n) = (patch.degree_u(), patch.degree_v());
        if degrees != Some((m, n)) {
            writeln!(out, "deg {m} {n}")?;
            degrees = Some((m, n));
        }
        let count = patch.points().len();
        let refs: Vec<String> = indices[first..first + count]
            .iter()
            .map(|k| (k + 1).to_string())
            .collect();
        first += count;
        writeln!(out, "surf 0 1 0 1 {}", refs.join(" "))?;
        writeln!(out, "parm u 0 1\nparm v 0 1\nend")?;
    }
    out.flush()
}
