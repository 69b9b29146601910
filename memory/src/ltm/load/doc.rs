//! One document's problems and the typed readers every check uses: each reader
//! reports what it found wrong at the node's position and returns `None`, so a
//! check can go on and report everything a document has at once.

use std::path::Path;

use spoac_ipc_schema::Name;

use crate::ltm::json::{self, Json, JsonString, Member, Node, Pos};
use crate::ltm::report::{DocKind, Problem, ProblemKind};

/// The problems of one document so far.
pub(super) struct Doc<'a> {
    file: &'a Path,
    problems: &'a mut Vec<Problem>,
    count_at_start: usize,
}

impl<'a> Doc<'a> {
    pub(super) fn new(file: &'a Path, problems: &'a mut Vec<Problem>) -> Doc<'a> {
        let count_at_start = problems.len();
        Doc { file, problems, count_at_start }
    }

    pub(super) fn report(&mut self, pos: Pos, kind: ProblemKind) {
        self.problems.push(Problem::new(self.file, pos, kind));
    }

    pub(super) fn is_clean(&self) -> bool {
        self.problems.len() == self.count_at_start
    }

    pub(super) fn wrong_type(&mut self, node: &Node, what: impl Into<String>, expected: &'static str) {
        self.report(node.pos, ProblemKind::WrongType { what: what.into(), expected, found: node.kind() });
    }

    pub(super) fn invalid(&mut self, pos: Pos, what: impl Into<String>, message: impl Into<String>) {
        self.report(pos, ProblemKind::InvalidValue { what: what.into(), message: message.into() });
    }

    /// Whether `member` is the first of its key among `seen` (then it is added to
    /// `seen`); a repeated key is reported where it repeats.
    pub(super) fn first_of_its_key<'n>(&mut self, seen: &mut Vec<&'n Member>, member: &'n Member) -> bool {
        if let Some(first) = seen.iter().find(|f| f.key == member.key) {
            self.report(
                member.key_pos,
                ProblemKind::DuplicateKey { key: member.key.clone(), first_line: first.key_pos.line },
            );
            return false;
        }
        seen.push(member);
        true
    }

    /// The members of `members` named in `allowed`, indexed like `allowed`; reports
    /// unknown and duplicate keys.
    pub(super) fn fields<'n>(
        &mut self,
        members: &'n [Member],
        allowed: &[&str],
        context: &str,
    ) -> Vec<Option<&'n Member>> {
        let mut found: Vec<Option<&Member>> = vec![None; allowed.len()];
        for member in members {
            match allowed.iter().position(|k| *k == member.key) {
                Some(i) => match found[i] {
                    Some(first) => self.report(
                        member.key_pos,
                        ProblemKind::DuplicateKey { key: member.key.clone(), first_line: first.key_pos.line },
                    ),
                    None => found[i] = Some(member),
                },
                None => self.report(
                    member.key_pos,
                    ProblemKind::UnknownKey {
                        key: member.key.clone(),
                        context: context.to_owned(),
                        expected: allowed.join(", "),
                    },
                ),
            }
        }
        found
    }

    pub(super) fn require<'n>(
        &mut self,
        member: Option<&'n Member>,
        key: &'static str,
        pos: Pos,
        context: &str,
    ) -> Option<&'n Member> {
        if member.is_none() {
            self.report(pos, ProblemKind::MissingKey { key, context: context.to_owned() });
        }
        member
    }

    pub(super) fn string<'n>(&mut self, node: &'n Node, what: &str) -> Option<&'n str> {
        let text = node.as_str();
        if text.is_none() {
            self.wrong_type(node, what, "a string");
        }
        text
    }

    /// An identifier (OAC, action, parameter, symbol name): non-empty, at most
    /// `NAME_CAPACITY` bytes, letters, digits, `_` and `-`, not starting with a digit or `-`.
    pub(super) fn identifier<'n>(&mut self, node: &'n Node, what: &str) -> Option<&'n str> {
        let text = self.string(node, what)?;
        match identifier_error(text) {
            None => Some(text),
            Some(message) => {
                self.invalid(node.pos, format!("{what} {text:?}"), message);
                None
            }
        }
    }

    pub(super) fn string_array<'n>(&mut self, node: &'n Node, what: &str) -> Option<Vec<&'n Node>> {
        let Some(items) = node.as_array() else {
            self.wrong_type(node, what, "an array of strings");
            return None;
        };
        let mut ok = true;
        for item in items {
            if item.as_str().is_none() {
                self.wrong_type(item, format!("an entry of {what}"), "a string");
                ok = false;
            }
        }
        ok.then(|| items.iter().collect())
    }

    /// PKS text: one string, or an array of strings (lines, joined with `\n`).
    pub(super) fn pks_text(&mut self, node: &Node, what: &str) -> Option<PksText> {
        match &node.value {
            Json::String(s) => Some(PksText { text: s.text.clone(), pieces: vec![(1, s.clone())], pos: node.pos }),
            Json::Array(items) => {
                let mut text = String::new();
                let mut pieces = Vec::new();
                let mut line = 1;
                for item in items {
                    let Some(s) = item.as_string() else {
                        self.wrong_type(item, format!("a line of {what}"), "a string");
                        return None;
                    };
                    if !pieces.is_empty() {
                        text.push('\n');
                    }
                    text.push_str(&s.text);
                    pieces.push((line, s.clone()));
                    line += s.line_count();
                }
                Some(PksText { text, pieces, pos: node.pos })
            }
            _ => {
                self.wrong_type(node, what, "a string or an array of lines");
                None
            }
        }
    }
}

pub(super) fn identifier_error(text: &str) -> Option<String> {
    let mut chars = text.chars();
    match chars.next() {
        None => return Some("must not be empty".into()),
        Some(c) if !(c.is_alphabetic() || c == '_') => {
            return Some("must start with a letter or '_'".into());
        }
        _ => {}
    }
    if let Some(bad) = text.chars().find(|c| !(c.is_alphanumeric() || *c == '_' || *c == '-')) {
        return Some(format!("contains {bad:?}; only letters, digits, '_' and '-' are allowed"));
    }
    if Name::new(text).is_err() {
        return Some(format!("is {} bytes long; at most {} fit", text.len(), spoac_ipc_schema::NAME_CAPACITY));
    }
    None
}

/// PKS text from a document, with the way back from a position in the text to the file.
#[derive(Debug, Clone)]
pub(super) struct PksText {
    pub(super) text: String,
    /// (first line of the piece in `text`, the JSON string it came from).
    pieces: Vec<(u32, JsonString)>,
    pub(super) pos: Pos,
}

impl PksText {
    pub(super) fn source_pos(&self, line: u32, column: u32) -> Pos {
        for (first_line, piece) in self.pieces.iter().rev() {
            if line >= *first_line {
                return piece.source_pos(line - first_line + 1, column);
            }
        }
        self.pos
    }

    /// The file position of character `offset` of the text.
    pub(super) fn offset_pos(&self, offset: usize) -> Pos {
        let (mut line, mut column) = (1, 1);
        for c in self.text.chars().take(offset) {
            if c == '\n' {
                line += 1;
                column = 1;
            } else {
                column += 1;
            }
        }
        self.source_pos(line, column)
    }
}

pub(super) fn parse_root(doc: &mut Doc<'_>, text: &str, kind: DocKind) -> Option<Node> {
    let root = match json::parse(text) {
        Ok(root) => root,
        Err(e) => {
            doc.report(e.pos, ProblemKind::BadJson { message: e.message });
            return None;
        }
    };
    if root.as_object().is_none() {
        doc.wrong_type(&root, format!("an {kind} document"), "a JSON object");
        return None;
    }
    Some(root)
}
