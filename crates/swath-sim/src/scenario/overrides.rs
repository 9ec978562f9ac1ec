//! `key.path=value` overrides, applied to the parsed table before validation.

use toml::{Table, Value};

use super::ScenarioError;
use super::error::one_line;

fn err(arg: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Override { arg: arg.to_owned(), message: message.into() }
}

/// One step of a key path: a table key, or an index into an array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

/// `formation.initial_offsets[0][1]` as steps; `None` unless every dot-separated segment is a bare
/// key (letters, digits, `_`, `-`) followed by any number of `[index]`.
fn parse_path(key: &str) -> Option<Vec<Step<'_>>> {
    let mut steps = Vec::new();
    for segment in key.split('.').map(str::trim) {
        let (name, mut rest) = segment.split_at(segment.find('[').unwrap_or(segment.len()));
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return None;
        }
        steps.push(Step::Key(name));
        while !rest.is_empty() {
            let (index, tail) = rest.strip_prefix('[')?.split_once(']')?;
            if index.is_empty() || !index.chars().all(|c| c.is_ascii_digit()) {
                return None;
            }
            steps.push(Step::Index(index.parse().ok()?));
            rest = tail;
        }
    }
    Some(steps)
}

/// The path of `steps` as written: `formation.initial_offsets[0]`.
fn display_path(steps: &[Step<'_>]) -> String {
    let mut s = String::new();
    for step in steps {
        match step {
            Step::Key(k) if s.is_empty() => s.push_str(k),
            Step::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Applies one override `key.path=value` to `table`.
///
/// The key is a dotted path of bare TOML keys (letters, digits, `_`, `-`), each optionally
/// followed by array indices (`formation.initial_offsets[0][1]`); missing intermediate tables
/// are created, arrays are not (an index must name an existing entry). The value is parsed as
/// one TOML value.
pub(crate) fn apply(table: &mut Table, arg: &str) -> Result<(), ScenarioError> {
    let Some((key, value)) = arg.split_once('=') else {
        return Err(err(arg, "expected key.path=value, e.g. formation.spacing=3"));
    };
    let Some(path) = parse_path(key.trim()) else {
        return Err(err(
            arg,
            format!(
                "`{}` is not a dotted key of bare names (letters, digits, _ and -, each optionally \
                 followed by [index])",
                key.trim().escape_debug()
            ),
        ));
    };
    let value: Value = value.trim().parse().map_err(|e: toml::de::Error| {
        err(
            arg,
            format!(
                "`{}` is not a TOML value ({}); strings need quotes, e.g. name='\"my run\"' in a shell",
                value.trim().escape_debug(),
                one_line(e.message())
            ),
        )
    })?;
    set_in_table(table, &path, 0, value).map_err(|message| err(arg, message))
}

/// Sets `path[depth..]` (which starts with a key) inside `table` to `value`.
fn set_in_table(table: &mut Table, path: &[Step<'_>], depth: usize, value: Value) -> Result<(), String> {
    let Some(Step::Key(key)) = path.get(depth) else {
        return Err("empty key".into());
    };
    match path.get(depth + 1) {
        None => {
            table.insert((*key).to_owned(), value);
            Ok(())
        }
        Some(Step::Key(_)) => {
            match table.entry((*key).to_owned()).or_insert_with(|| Value::Table(Table::new())) {
                Value::Table(inner) => set_in_table(inner, path, depth + 1, value),
                other => Err(not_a(&path[..=depth], other, "a table")),
            }
        }
        Some(Step::Index(_)) => match table.get_mut(*key) {
            Some(Value::Array(array)) => set_in_array(array, path, depth + 1, value),
            Some(other) => Err(not_a(&path[..=depth], other, "an array")),
            None => {
                Err(format!("`{}` is not set, so it has no entries to index", display_path(&path[..=depth])))
            }
        },
    }
}

/// Sets `path[depth..]` (which starts with an index) inside `array` to `value`.
fn set_in_array(array: &mut [Value], path: &[Step<'_>], depth: usize, value: Value) -> Result<(), String> {
    let Some(&Step::Index(i)) = path.get(depth) else {
        return Err("empty key".into());
    };
    let len = array.len();
    let Some(entry) = array.get_mut(i) else {
        let allowed = if len == 0 { "it is empty".to_string() } else { format!("must be in 0..{len}") };
        return Err(format!("`{}`: index {i} out of range, {allowed}", display_path(&path[..=depth])));
    };
    match path.get(depth + 1) {
        None => {
            *entry = value;
            Ok(())
        }
        Some(Step::Key(_)) => match entry {
            Value::Table(inner) => set_in_table(inner, path, depth + 1, value),
            other => Err(not_a(&path[..=depth], other, "a table")),
        },
        Some(Step::Index(_)) => match entry {
            Value::Array(inner) => set_in_array(inner, path, depth + 1, value),
            other => Err(not_a(&path[..=depth], other, "an array")),
        },
    }
}

fn not_a(path: &[Step<'_>], found: &Value, wanted: &str) -> String {
    format!("`{}` is {} {}, not {wanted}", display_path(path), article(found.type_str()), found.type_str())
}

fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" }
}

/// Replaces `seed`. TOML integers are signed 64-bit, so larger seeds cannot be written.
pub(crate) fn set_seed(table: &mut Table, seed: u64) -> Result<(), ScenarioError> {
    let value = i64::try_from(seed).map_err(|_| {
        err(
            &format!("seed={seed}"),
            format!("seed must be in 0..={} (TOML integers are signed 64-bit)", i64::MAX),
        )
    })?;
    table.insert("seed".to_owned(), Value::Integer(value));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn an_index_sets_one_entry_of_an_existing_array() {
        let mut t = table("[formation]\ninitial_offsets = [[0.5, -0.5, 0.2], [0.0, 0.0, 0.0]]\n");
        apply(&mut t, "formation.initial_offsets[1][2]=0.3").unwrap();
        apply(&mut t, "formation.initial_offsets[0]=[1.0, 2.0, 3.0]").unwrap();
        assert_eq!(
            t["formation"]["initial_offsets"],
            "[[1.0, 2.0, 3.0], [0.0, 0.0, 0.3]]".parse::<Value>().unwrap()
        );
    }

    #[test]
    fn a_bad_index_names_the_path_and_the_range() {
        let mut t = table("a = [[1, 2]]\nb = 3\n");
        let msg = |t: &mut Table, arg: &str| apply(t, arg).unwrap_err().to_string();
        assert_eq!(
            msg(&mut t, "a[0][2]=1"),
            "override `a[0][2]=1`: `a[0][2]`: index 2 out of range, must be in 0..2"
        );
        assert_eq!(msg(&mut t, "b[0]=1"), "override `b[0]=1`: `b` is an integer, not an array");
        assert_eq!(msg(&mut t, "c[0]=1"), "override `c[0]=1`: `c` is not set, so it has no entries to index");
        assert!(msg(&mut t, "a[x]=1").contains("is not a dotted key"));
        assert!(msg(&mut t, "a[]=1").contains("is not a dotted key"));
        assert!(msg(&mut t, "a[0]x=1").contains("is not a dotted key"));
    }

    #[test]
    fn paths_parse_into_keys_and_indices() {
        assert_eq!(
            parse_path("f.o[0][12].x"),
            Some(vec![Step::Key("f"), Step::Key("o"), Step::Index(0), Step::Index(12), Step::Key("x")])
        );
        assert_eq!(parse_path("f..x"), None);
        assert_eq!(display_path(&parse_path("f.o[0][12].x").unwrap()), "f.o[0][12].x");
    }
}
