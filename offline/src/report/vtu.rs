//! ParaView/VTK XML UnstructuredGrid (`.vtu`) files of nodal results, so analysts open
//! stress and damage in the viewer they already use. The component's FE cells are written
//! (8-node hexahedra as VTK_HEXAHEDRON, beams as VTK_LINE), so ParaView shows the solid
//! coloured by point data; a mesh without cells (imported matrices) gets one VTK_VERTEX
//! per node instead, shown with the "Points" representation.

use std::io::Write;

/// One point-data array: `components` values per point (1 scalar, 3 vector).
#[derive(Clone, Copy, Debug)]
pub struct PointField<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: &'a [f64],
}

/// VTK cell type numbers (vtkCellType.h).
pub const VTK_VERTEX: u8 = 1;
pub const VTK_LINE: u8 = 3;
pub const VTK_HEXAHEDRON: u8 = 12;
pub const VTK_TRIANGLE: u8 = 5;

/// Cells of the grid, node indices into the points.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cells<'a> {
    /// `8·n` indices, VTK_HEXAHEDRON node order (bottom face counter-clockwise, then top).
    pub hex8: &'a [u32],
    /// `2·n` indices.
    pub line2: &'a [u32],
    /// `3·n` indices: surface triangles (of tetrahedra and wedges).
    pub tri3: &'a [u32],
}

/// Writes an ASCII VTU file of `points` with the given point data. Every field must have
/// `components × points` values, and names must be non-empty XML-safe identifiers.
pub fn write_vtu<W: Write>(
    w: &mut W,
    points: &[[f64; 3]],
    cells: Cells,
    fields: &[PointField],
) -> std::io::Result<()> {
    let n = points.len();
    let invalid = |m: String| std::io::Error::new(std::io::ErrorKind::InvalidInput, m);
    if !cells.hex8.len().is_multiple_of(8)
        || !cells.line2.len().is_multiple_of(2)
        || !cells.tri3.len().is_multiple_of(3)
    {
        return Err(invalid(format!(
            "VTU cells: {} hexahedron, {} line and {} triangle indices are not multiples of 8, 2 and 3",
            cells.hex8.len(),
            cells.line2.len(),
            cells.tri3.len()
        )));
    }
    if let Some(&a) = cells
        .hex8
        .iter()
        .chain(cells.line2)
        .chain(cells.tri3)
        .find(|&&a| a as usize >= n)
    {
        return Err(invalid(format!(
            "VTU cells: node index {a} out of range ({n} points)"
        )));
    }
    // Connectivity, offsets (end of each cell) and types: hexahedra, lines, triangles.
    let (n_hex, n_line, n_tri) = (
        cells.hex8.len() / 8,
        cells.line2.len() / 2,
        cells.tri3.len() / 3,
    );
    let (conn, offsets, types): (Vec<u64>, Vec<u64>, Vec<u8>) = if n_hex + n_line + n_tri == 0 {
        (
            (0..n as u64).collect(),
            (1..=n as u64).collect(),
            vec![VTK_VERTEX; n],
        )
    } else {
        (
            cells
                .hex8
                .iter()
                .chain(cells.line2)
                .chain(cells.tri3)
                .map(|&a| a as u64)
                .collect(),
            (1..=n_hex as u64)
                .map(|c| 8 * c)
                .chain((1..=n_line as u64).map(|c| 8 * n_hex as u64 + 2 * c))
                .chain((1..=n_tri as u64).map(|c| 8 * n_hex as u64 + 2 * n_line as u64 + 3 * c))
                .collect(),
            [VTK_HEXAHEDRON]
                .repeat(n_hex)
                .into_iter()
                .chain([VTK_LINE].repeat(n_line))
                .chain([VTK_TRIANGLE].repeat(n_tri))
                .collect(),
        )
    };
    let n_cells = types.len();
    for f in fields {
        let ok_name = !f.name.is_empty()
            && f.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok_name || f.components == 0 || f.values.len() != n * f.components {
            return Err(invalid(format!(
                "VTU field {:?}: {} values for {n} points × {} components",
                f.name,
                f.values.len(),
                f.components
            )));
        }
    }
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        w,
        r#"<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">"#
    )?;
    writeln!(w, "  <UnstructuredGrid>")?;
    writeln!(
        w,
        r#"    <Piece NumberOfPoints="{n}" NumberOfCells="{n_cells}">"#
    )?;
    let scalar = fields
        .iter()
        .find(|f| f.components == 1)
        .map(|f| f.name)
        .unwrap_or("");
    let vector = fields
        .iter()
        .find(|f| f.components == 3)
        .map(|f| f.name)
        .unwrap_or("");
    writeln!(
        w,
        r#"      <PointData Scalars="{scalar}" Vectors="{vector}">"#
    )?;
    for f in fields {
        writeln!(
            w,
            r#"        <DataArray type="Float64" Name="{}" NumberOfComponents="{}" format="ascii">"#,
            f.name, f.components
        )?;
        for chunk in f.values.chunks(6 * f.components.max(1)) {
            write!(w, "         ")?;
            for v in chunk {
                // VTK reads "nan"/"inf" inconsistently; non-finite values are written as 0
                // only if the caller let them through, which the stress stage does not.
                let v = if v.is_finite() { *v } else { 0.0 };
                write!(w, " {v:e}")?;
            }
            writeln!(w)?;
        }
        writeln!(w, "        </DataArray>")?;
    }
    writeln!(w, "      </PointData>")?;
    writeln!(w, "      <Points>")?;
    writeln!(
        w,
        r#"        <DataArray type="Float64" NumberOfComponents="3" format="ascii">"#
    )?;
    for p in points {
        writeln!(w, "          {:e} {:e} {:e}", p[0], p[1], p[2])?;
    }
    writeln!(w, "        </DataArray>")?;
    writeln!(w, "      </Points>")?;
    writeln!(w, "      <Cells>")?;
    writeln!(
        w,
        r#"        <DataArray type="Int64" Name="connectivity" format="ascii">"#
    )?;
    write_ints(w, &conn)?;
    writeln!(w, "        </DataArray>")?;
    writeln!(
        w,
        r#"        <DataArray type="Int64" Name="offsets" format="ascii">"#
    )?;
    write_ints(w, &offsets)?;
    writeln!(w, "        </DataArray>")?;
    writeln!(
        w,
        r#"        <DataArray type="UInt8" Name="types" format="ascii">"#
    )?;
    write_ints(w, &types.iter().map(|&t| t as u64).collect::<Vec<_>>())?;
    writeln!(w, "        </DataArray>")?;
    writeln!(w, "      </Cells>")?;
    writeln!(w, "    </Piece>")?;
    writeln!(w, "  </UnstructuredGrid>")?;
    writeln!(w, "</VTKFile>")?;
    Ok(())
}

fn write_ints<W: Write>(w: &mut W, v: &[u64]) -> std::io::Result<()> {
    for chunk in v.chunks(16) {
        write!(w, "         ")?;
        for x in chunk {
            write!(w, " {x}")?;
        }
        writeln!(w)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pulls the numbers of the `DataArray` named `name` back out of the XML.
    fn array(xml: &str, name: &str) -> Vec<f64> {
        let tag = format!("Name=\"{name}\"");
        let start = xml.find(&tag).unwrap();
        let body_start = start + xml[start..].find('>').unwrap() + 1;
        let body_end = body_start + xml[body_start..].find("</DataArray>").unwrap();
        xml[body_start..body_end]
            .split_whitespace()
            .map(|s| s.parse().unwrap())
            .collect()
    }

    #[test]
    fn writes_points_fields_and_vertex_cells() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.5, -0.25], [0.1, 0.2, 0.3]];
        let vm = [1e8, 2.5e8, 3.0];
        let dmg = [0.0, 1e-3, 0.5];
        let normal = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let mut buf = Vec::new();
        write_vtu(
            &mut buf,
            &pts,
            Cells::default(),
            &[
                PointField {
                    name: "max_von_mises_pa",
                    components: 1,
                    values: &vm,
                },
                PointField {
                    name: "damage",
                    components: 1,
                    values: &dmg,
                },
                PointField {
                    name: "critical_plane_normal",
                    components: 3,
                    values: &normal,
                },
            ],
        )
        .unwrap();
        let xml = String::from_utf8(buf).unwrap();
        assert!(xml.contains(r#"NumberOfPoints="3" NumberOfCells="3""#));
        assert_eq!(array(&xml, "max_von_mises_pa"), vm);
        assert_eq!(array(&xml, "damage"), dmg);
        assert_eq!(array(&xml, "critical_plane_normal"), normal);
        assert_eq!(array(&xml, "offsets"), [1.0, 2.0, 3.0]);
        assert_eq!(array(&xml, "types"), [1.0, 1.0, 1.0]);
        // Balanced tags.
        assert_eq!(
            xml.matches("<DataArray").count(),
            xml.matches("</DataArray>").count()
        );
        let bad = write_vtu(
            &mut Vec::new(),
            &pts,
            Cells::default(),
            &[PointField {
                name: "x",
                components: 1,
                values: &[1.0],
            }],
        );
        assert!(bad.is_err());
    }

    #[test]
    fn writes_hexahedra_and_lines_with_offsets_and_types() {
        // Two hexahedra sharing a face (12 nodes) and a beam sticking out of the last node.
        let mut pts = Vec::new();
        for k in 0..2 {
            for j in 0..2 {
                for i in 0..3 {
                    pts.push([i as f64, j as f64, k as f64]);
                }
            }
        }
        pts.push([3.0, 0.0, 0.0]);
        let id = |i: u32, j: u32, k: u32| i + 3 * (j + 2 * k);
        let hex = |i: u32| {
            [
                id(i, 0, 0),
                id(i + 1, 0, 0),
                id(i + 1, 1, 0),
                id(i, 1, 0),
                id(i, 0, 1),
                id(i + 1, 0, 1),
                id(i + 1, 1, 1),
                id(i, 1, 1),
            ]
        };
        let hex8: Vec<u32> = hex(0).into_iter().chain(hex(1)).collect();
        let line2 = [id(2, 0, 0), 12];
        let flag: Vec<f64> = (0..13).map(|k| k as f64).collect();
        let mut buf = Vec::new();
        let cells = Cells {
            hex8: &hex8,
            line2: &line2,
            tri3: &[],
        };
        write_vtu(
            &mut buf,
            &pts,
            cells,
            &[PointField {
                name: "surface",
                components: 1,
                values: &flag,
            }],
        )
        .unwrap();
        let xml = String::from_utf8(buf).unwrap();
        assert!(xml.contains(r#"NumberOfPoints="13" NumberOfCells="3""#));
        let conn: Vec<u32> = array(&xml, "connectivity")
            .iter()
            .map(|&v| v as u32)
            .collect();
        assert_eq!(conn, [hex8.as_slice(), &line2].concat());
        assert_eq!(array(&xml, "offsets"), [8.0, 16.0, 18.0]);
        assert_eq!(array(&xml, "types"), [12.0, 12.0, 3.0]);
        assert_eq!(array(&xml, "surface"), flag);
        // Cells pointing past the points, or a torn cell, are refused.
        for (h, l) in [(&hex8[..7], &line2[..]), (&hex8[..], &[12, 13][..])] {
            let bad = write_vtu(
                &mut Vec::new(),
                &pts,
                Cells {
                    hex8: h,
                    line2: l,
                    tri3: &[],
                },
                &[],
            );
            assert!(bad.is_err());
        }
    }
}
