//! ParaView/VTK XML UnstructuredGrid (`.vtu`) files of nodal results, so analysts open
//! stress and damage in the viewer they already use. Nodes are written as points with one
//! vertex cell each (the component's element connectivity is not carried to the stress
//! stage); ParaView shows them with "Points" or "Point Gaussian" representation.

use std::io::Write;

/// One point-data array: `components` values per point (1 scalar, 3 vector).
#[derive(Clone, Copy, Debug)]
pub struct PointField<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: &'a [f64],
}

/// Writes an ASCII VTU file of `points` with the given point data. Every field must have
/// `components × points` values, and names must be non-empty XML-safe identifiers.
pub fn write_vtu<W: Write>(
    w: &mut W,
    points: &[[f64; 3]],
    fields: &[PointField],
) -> std::io::Result<()> {
    let n = points.len();
    for f in fields {
        let ok_name = !f.name.is_empty()
            && f.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok_name || f.components == 0 || f.values.len() != n * f.components {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!(
                    "VTU field {:?}: {} values for {n} points × {} components",
                    f.name,
                    f.values.len(),
                    f.components
                ),
            ));
        }
    }
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        w,
        r#"<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">"#
    )?;
    writeln!(w, "  <UnstructuredGrid>")?;
    writeln!(w, r#"    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">"#)?;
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
    write_ints(w, (0..n as u64).collect::<Vec<_>>().as_slice())?;
    writeln!(w, "        </DataArray>")?;
    writeln!(
        w,
        r#"        <DataArray type="Int64" Name="offsets" format="ascii">"#
    )?;
    write_ints(w, (1..=n as u64).collect::<Vec<_>>().as_slice())?;
    writeln!(w, "        </DataArray>")?;
    writeln!(
        w,
        r#"        <DataArray type="UInt8" Name="types" format="ascii">"#
    )?;
    // VTK_VERTEX = 1
    write_ints(w, vec![1u64; n].as_slice())?;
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
            &[PointField {
                name: "x",
                components: 1,
                values: &[1.0],
            }],
        );
        assert!(bad.is_err());
    }
}
