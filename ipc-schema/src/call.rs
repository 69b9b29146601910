//! The one parser of `name(a, b)` calls: ground facts told on the command line
//! (`inHand(cup1, rightHand)`), OAC instances in events and plans
//! (`grasp(cup1, Stove, leftHand)`), and the atoms inside a goal formula.
//!
//! Errors point at the 1-based column of the problem and say what was expected.
//!
//! ```
//! use spoac_ipc_schema::call::{find_calls, parse_call};
//!
//! let call = parse_call("grasp(cup1, Stove, leftHand)")?;
//! assert_eq!(call.name, "grasp");
//! assert_eq!(call.arg_texts().collect::<Vec<_>>(), ["cup1", "Stove", "leftHand"]);
//! assert_eq!(parse_call("grasp(cup1,)").unwrap_err().column, 12);
//!
//! let atoms: Vec<_> = find_calls("K(objLocation(cup1, Sideboard)) & !K(objOpen(Fridge))").collect();
//! assert_eq!(atoms[0].name, "objLocation");
//! # Ok::<(), spoac_ipc_schema::call::CallError>(())
//! ```

use core::fmt;

/// One argument of a call and where it stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Arg<'a> {
    /// The argument, trimmed.
    pub text: &'a str,
    /// 1-based column of its first character in the parsed text.
    pub column: usize,
}

/// A parsed `name(a, b)`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Call<'a> {
    /// The name before `(`, trimmed.
    pub name: &'a str,
    /// 1-based column of the name.
    pub column: usize,
    /// The arguments in order (none for `name()`).
    pub args: Vec<Arg<'a>>,
}

impl<'a> Call<'a> {
    /// The arguments' texts.
    pub fn arg_texts(&self) -> impl Iterator<Item = &'a str> + '_ {
        self.args.iter().map(|a| a.text)
    }
}

/// A text that is not a call.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CallError {
    /// The text given.
    pub text: String,
    /// 1-based column of the problem.
    pub column: usize,
    /// What was expected there.
    pub expected: &'static str,
}

impl fmt::Display for CallError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}, column {}: expected {}", self.text, self.column, self.expected)
    }
}

impl std::error::Error for CallError {}

/// Whether `c` may stand in a name or an argument.
fn is_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '?')
}

/// Parses the whole of `text` as one call `name(arg, …)`; white space around the
/// parts is allowed, anything else before or after is an error.
pub fn parse_call(text: &str) -> Result<Call<'_>, CallError> {
    let error = |byte: usize, expected: &'static str| CallError {
        text: text.to_owned(),
        column: text[..byte.min(text.len())].chars().count() + 1,
        expected,
    };
    let start = text.len() - text.trim_start().len();
    let Some(open) = text.find('(') else {
        // Point just past the name (and any space after it), where `(` belongs.
        let name_end = text[start..].find(|c: char| !is_name_char(c)).map_or(text.len(), |i| start + i);
        let at = name_end + (text[name_end..].len() - text[name_end..].trim_start().len());
        return Err(error(at.min(text.trim_end().len()), "`(` after the name"));
    };
    let name = text[start..open].trim_end();
    if name.is_empty() {
        return Err(error(start, "a name (letters, digits, `-`, `_`, `.`)"));
    }
    if let Some((i, _)) = name.char_indices().find(|&(_, c)| !is_name_char(c)) {
        return Err(error(start + i, "a name (letters, digits, `-`, `_`, `.`)"));
    }
    let Some(close_rel) = text[open..].find(')') else {
        return Err(error(text.trim_end().len(), "`)` at the end"));
    };
    let close = open + close_rel;
    if !text[close + 1..].trim().is_empty() {
        return Err(error(
            close + 1 + (text[close + 1..].len() - text[close + 1..].trim_start().len()),
            "nothing after `)`",
        ));
    }
    let args = parse_args(text, open + 1, close).map_err(|(byte, expected)| error(byte, expected))?;
    Ok(Call { name, column: text[..start].chars().count() + 1, args })
}

/// The arguments between byte `from` and `to` (exclusive) of `text`.
fn parse_args(text: &str, from: usize, to: usize) -> Result<Vec<Arg<'_>>, (usize, &'static str)> {
    let inner = &text[from..to];
    if inner.trim().is_empty() {
        return Ok(Vec::new());
    }
    let mut args = Vec::new();
    let mut at = from;
    for part in inner.split(',') {
        let lead = part.len() - part.trim_start().len();
        let arg = part.trim();
        if arg.is_empty() {
            return Err((at + lead, "an argument"));
        }
        if let Some((i, _)) = arg.char_indices().find(|&(_, c)| !is_name_char(c)) {
            return Err((at + lead + i, "an argument (letters, digits, `-`, `_`, `.`) or `,` or `)`"));
        }
        args.push(Arg { text: arg, column: text[..at + lead].chars().count() + 1 });
        at += part.len() + 1;
    }
    Ok(args)
}

/// Every innermost call in `text` (a formula such as `K(inHand(cup1, rightHand)) &
/// !K(objOpen(Fridge))`): the atoms whose arguments are plain names. Calls whose
/// parentheses hold another call (`K(…)`) are skipped; so is anything malformed.
pub fn find_calls(text: &str) -> impl Iterator<Item = Call<'_>> {
    text.match_indices('(').filter_map(move |(open, _)| {
        let name_start = text[..open].rfind(|c: char| !is_name_char(c)).map_or(0, |i| i + 1);
        let name = &text[name_start..open];
        if name.is_empty() {
            return None;
        }
        let close = open + 1 + text[open + 1..].find([')', '('])?;
        if text.as_bytes()[close] != b')' {
            return None;
        }
        let args = parse_args(text, open + 1, close).ok()?;
        Some(Call { name, column: text[..name_start].chars().count() + 1, args })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_call_parses_with_the_columns_of_its_parts() {
        let call = parse_call("  inHand( cup1 ,rightHand ) ").unwrap();
        assert_eq!(call.name, "inHand");
        assert_eq!(call.column, 3);
        assert_eq!(call.args, [Arg { text: "cup1", column: 11 }, Arg { text: "rightHand", column: 17 }]);
        assert!(parse_call("look-around()").unwrap().args.is_empty());
    }

    #[test]
    fn malformed_calls_name_the_column_and_what_was_expected() {
        let cases: [(&str, usize, &str); 9] = [
            ("inHand", 7, "`(` after the name"),
            ("inHand cup1", 8, "`(` after the name"),
            ("(cup1)", 1, "a name"),
            ("in Hand(cup1)", 3, "a name"),
            ("inHand(cup1", 12, "`)` at the end"),
            ("inHand(cup1) x", 14, "nothing after"),
            ("inHand(cup1,)", 13, "an argument"),
            ("inHand(, cup1)", 8, "an argument"),
            ("inHand(cu p1)", 10, "an argument (letters"),
        ];
        for (text, column, expected) in cases {
            let error = parse_call(text).unwrap_err();
            assert_eq!(error.column, column, "{text}: {error}");
            assert!(error.expected.starts_with(expected), "{text}: {error}");
            assert!(error.to_string().contains(&format!("column {column}")), "{error}");
        }
    }

    #[test]
    fn the_atoms_of_a_formula_are_found_and_wrappers_are_skipped() {
        let goal = "K(objLocation(cup1, Sideboard)) & !K(objOpen(Fridge)) & K(robotLocation = Stove)";
        let atoms: Vec<(&str, Vec<&str>)> = find_calls(goal).map(|c| (c.name, c.arg_texts().collect())).collect();
        assert_eq!(atoms, [("objLocation", vec!["cup1", "Sideboard"]), ("objOpen", vec!["Fridge"])]);
        assert_eq!(find_calls("(a, b) & f(").count(), 0);
    }
}
