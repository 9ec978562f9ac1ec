//! The results table: one row per run, its columns derived from the records, written as CSV and
//! (feature `parquet`) Parquet.
//!
//! Columns: `run`, `point`, `seed`, one per axis (named by its key), `error` (empty when the run
//! completed), then every leaf of `metrics.json` flattened to a dotted name (`leader.wall_err.max`,
//! `followers[0].settle_time`): keys in name order at each level, array entries in order. Metric
//! columns are found in the records, not listed here, so that a metric added to `metrics.json`
//! appears in the table by itself. The metric `seed` (it is the `seed` column) and any metric
//! named like an axis are left out. A column's type is the narrowest that holds all its cells:
//! integer, float, boolean or text; a cell that does not apply (a `null`, a follower that a run
//! does not have) is empty.

use serde_json::Value as Json;
use toml::Value as Toml;

/// One cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// Empty: `null`, or the column does not apply to this row.
    Null,
    /// A whole number.
    Int(i64),
    /// A number.
    Float(f64),
    /// True or false.
    Bool(bool),
    /// Text.
    Text(String),
}

/// The type of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Whole numbers (Parquet INT64).
    Int,
    /// Numbers (Parquet DOUBLE).
    Float,
    /// Booleans.
    Bool,
    /// Text (Parquet UTF8).
    Text,
}

/// A column: its name, type and cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Name.
    pub name: String,
    /// Type.
    pub kind: Kind,
    /// One cell per row.
    pub cells: Vec<Cell>,
}

/// The table.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// The columns, all of the same length.
    pub columns: Vec<Column>,
}

/// What goes into one row.
#[derive(Debug, Clone)]
pub struct Row<'a> {
    /// Run index.
    pub run: u64,
    /// Parameter point.
    pub point: u64,
    /// Seed.
    pub seed: u64,
    /// Axis values, in axis order.
    pub params: &'a [(String, Toml)],
    /// The error of a failed run.
    pub error: Option<&'a str>,
    /// The metrics as JSON (`metrics.json`), when the run completed.
    pub metrics: Option<&'a Json>,
}

impl Table {
    /// The table of `rows`, in the order given.
    pub fn build(axis_keys: &[&str], rows: &[Row<'_>]) -> Table {
        let n = rows.len();
        let mut columns: Vec<(String, Vec<Cell>)> = Vec::new();
        let fixed =
            |name: &str, f: &dyn Fn(&Row<'_>) -> Cell| (name.to_owned(), rows.iter().map(f).collect());
        columns.push(fixed("run", &|r| int(r.run)));
        columns.push(fixed("point", &|r| int(r.point)));
        columns.push(fixed("seed", &|r| int(r.seed)));
        for (a, key) in axis_keys.iter().enumerate() {
            columns.push(fixed(key, &|r| r.params.get(a).map_or(Cell::Null, |(_, v)| toml_cell(v))));
        }
        columns.push(fixed("error", &|r| r.error.map_or(Cell::Null, |e| Cell::Text(e.to_owned()))));
        let taken: Vec<String> = columns.iter().map(|c| c.0.clone()).collect();

        // Metric names in JSON order, merged over the rows: a name first seen in a later row
        // goes right after the name that precedes it there.
        let mut names: Vec<String> = Vec::new();
        let mut flat_rows: Vec<Vec<(String, Cell)>> = Vec::with_capacity(n);
        for row in rows {
            let mut flat = Vec::new();
            if let Some(m) = row.metrics {
                flatten(m, String::new(), &mut flat);
            }
            flat.retain(|(name, _)| name != "seed" && !taken.contains(name));
            let mut at = 0;
            for (name, _) in &flat {
                match names.iter().position(|x| x == name) {
                    Some(i) => at = i + 1,
                    None => {
                        names.insert(at, name.clone());
                        at += 1;
                    }
                }
            }
            flat_rows.push(flat);
        }
        let index: std::collections::HashMap<&str, usize> =
            names.iter().enumerate().map(|(i, s)| (s.as_str(), i)).collect();
        let mut metric_cells: Vec<Vec<Cell>> = vec![vec![Cell::Null; n]; names.len()];
        for (r, flat) in flat_rows.into_iter().enumerate() {
            for (name, cell) in flat {
                if let Some(&c) = index.get(name.as_str()) {
                    metric_cells[c][r] = cell;
                }
            }
        }
        columns.extend(names.into_iter().zip(metric_cells));
        Table {
            columns: columns
                .into_iter()
                .map(|(name, cells)| {
                    let kind = kind_of(&cells);
                    let cells = cells.into_iter().map(|c| coerce(c, kind)).collect();
                    Column { name, kind, cells }
                })
                .collect(),
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.cells.len())
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// The table as CSV (RFC 4180: a header line, `\n` line ends, fields quoted where needed).
    /// Floats in their shortest form that reads back to the same number (ryu).
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        let header: Vec<String> = self.columns.iter().map(|c| quote(&c.name)).collect();
        out.push_str(&header.join(","));
        out.push('\n');
        for r in 0..self.rows() {
            for (i, c) in self.columns.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                match &c.cells[r] {
                    Cell::Null => {}
                    Cell::Int(v) => out.push_str(&v.to_string()),
                    Cell::Float(v) => out.push_str(ryu::Buffer::new().format(*v)),
                    Cell::Bool(v) => out.push_str(if *v { "true" } else { "false" }),
                    Cell::Text(s) => out.push_str(&quote(s)),
                }
            }
            out.push('\n');
        }
        out
    }
}

fn int(v: u64) -> Cell {
    i64::try_from(v).map_or_else(|_| Cell::Text(v.to_string()), Cell::Int)
}

fn toml_cell(v: &Toml) -> Cell {
    match v {
        Toml::Integer(i) => Cell::Int(*i),
        Toml::Float(x) if x.is_finite() => Cell::Float(*x),
        Toml::Boolean(b) => Cell::Bool(*b),
        Toml::String(s) => Cell::Text(s.clone()),
        other => Cell::Text(other.to_string()),
    }
}

/// The leaves of `v`, named by their path: `a.b`, `a[0].b`.
fn flatten(v: &Json, prefix: String, out: &mut Vec<(String, Cell)>) {
    match v {
        Json::Object(map) => {
            for (k, x) in map {
                let name = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                flatten(x, name, out);
            }
        }
        Json::Array(items) => {
            for (i, x) in items.iter().enumerate() {
                flatten(x, format!("{prefix}[{i}]"), out);
            }
        }
        Json::Null => out.push((prefix, Cell::Null)),
        Json::Bool(b) => out.push((prefix, Cell::Bool(*b))),
        Json::String(s) => out.push((prefix, Cell::Text(s.clone()))),
        Json::Number(n) => {
            let cell = if let Some(i) = n.as_i64() {
                Cell::Int(i)
            } else if n.is_u64() {
                Cell::Text(n.to_string())
            } else {
                n.as_f64().filter(|x| x.is_finite()).map_or(Cell::Null, Cell::Float)
            };
            out.push((prefix, cell));
        }
    }
}

fn kind_of(cells: &[Cell]) -> Kind {
    let mut kind: Option<Kind> = None;
    for c in cells {
        let k = match c {
            Cell::Null => continue,
            Cell::Int(_) => Kind::Int,
            Cell::Float(_) => Kind::Float,
            Cell::Bool(_) => Kind::Bool,
            Cell::Text(_) => Kind::Text,
        };
        kind = Some(match (kind, k) {
            (None, k) => k,
            (Some(a), b) if a == b => a,
            (Some(Kind::Int), Kind::Float) | (Some(Kind::Float), Kind::Int) => Kind::Float,
            _ => Kind::Text,
        });
    }
    // A column of empty cells only is written as numbers (all empty).
    kind.unwrap_or(Kind::Float)
}

fn coerce(c: Cell, kind: Kind) -> Cell {
    match (c, kind) {
        (Cell::Null, _) => Cell::Null,
        (Cell::Int(i), Kind::Float) => Cell::Float(i as f64),
        (Cell::Int(i), Kind::Text) => Cell::Text(i.to_string()),
        (Cell::Float(x), Kind::Text) => Cell::Text(ryu::Buffer::new().format(x).to_owned()),
        (Cell::Bool(b), Kind::Text) => Cell::Text(b.to_string()),
        (c, _) => c,
    }
}

fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_owned() }
}

/// The table as Parquet bytes: one row group, no compression, nullable INT64 / DOUBLE /
/// BOOLEAN / UTF8 columns named as in the CSV.
#[cfg(feature = "parquet")]
pub fn to_parquet(table: &Table) -> Result<Vec<u8>, String> {
    use std::sync::Arc;

    use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray};
    use arrow_schema::{DataType, Field, Schema};
    use parquet::arrow::ArrowWriter;
    use parquet::file::properties::WriterProperties;

    let mut fields = Vec::with_capacity(table.columns.len());
    let mut arrays: Vec<ArrayRef> = Vec::with_capacity(table.columns.len());
    for c in &table.columns {
        let (data_type, array): (DataType, ArrayRef) = match c.kind {
            Kind::Int => (
                DataType::Int64,
                Arc::new(
                    c.cells
                        .iter()
                        .map(|x| if let Cell::Int(v) = x { Some(*v) } else { None })
                        .collect::<Int64Array>(),
                ),
            ),
            Kind::Float => (
                DataType::Float64,
                Arc::new(
                    c.cells
                        .iter()
                        .map(|x| if let Cell::Float(v) = x { Some(*v) } else { None })
                        .collect::<Float64Array>(),
                ),
            ),
            Kind::Bool => (
                DataType::Boolean,
                Arc::new(
                    c.cells
                        .iter()
                        .map(|x| if let Cell::Bool(v) = x { Some(*v) } else { None })
                        .collect::<BooleanArray>(),
                ),
            ),
            Kind::Text => (
                DataType::Utf8,
                Arc::new(
                    c.cells
                        .iter()
                        .map(|x| if let Cell::Text(v) = x { Some(v.as_str()) } else { None })
                        .collect::<StringArray>(),
                ),
            ),
        };
        fields.push(Field::new(c.name.clone(), data_type, true));
        arrays.push(array);
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| e.to_string())?;
    let props = WriterProperties::builder().set_created_by("swath sweep".to_owned()).build();
    let mut bytes = Vec::new();
    let mut writer = ArrowWriter::try_new(&mut bytes, schema, Some(props)).map_err(|e| e.to_string())?;
    writer.write(&batch).map_err(|e| e.to_string())?;
    writer.close().map_err(|e| e.to_string())?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_columns_come_from_the_json_in_order_and_merge_over_rows() {
        let m1: Json = serde_json::from_str(r#"{"seed": 1, "a": 1.5, "f": [{"x": 1}], "z": null}"#).unwrap();
        let m2: Json =
            serde_json::from_str(r#"{"seed": 2, "a": 2, "f": [{"x": 1}, {"x": 2}], "z": "t"}"#).unwrap();
        let params = [("k".to_string(), Toml::Float(0.5))];
        let rows = [
            Row { run: 0, point: 0, seed: 1, params: &params, error: None, metrics: Some(&m1) },
            Row { run: 1, point: 0, seed: 2, params: &params, error: None, metrics: Some(&m2) },
            Row { run: 2, point: 1, seed: 1, params: &params, error: Some("bad, \"very\""), metrics: None },
        ];
        let t = Table::build(&["k"], &rows);
        let names: Vec<&str> = t.columns.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["run", "point", "seed", "k", "error", "a", "f[0].x", "f[1].x", "z"]);
        assert_eq!(t.column("a").unwrap().kind, Kind::Float);
        assert_eq!(t.column("z").unwrap().kind, Kind::Text);
        assert_eq!(
            t.to_csv(),
            "run,point,seed,k,error,a,f[0].x,f[1].x,z\n0,0,1,0.5,,1.5,1,,\n1,0,2,0.5,,2.0,1,2,t\n2,1,1,0.5,\"bad, \"\"very\"\"\",,,,\n"
        );
    }
}
