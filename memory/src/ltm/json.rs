//! A small JSON reader that keeps positions: every value and object key carries the
//! 1-based line and column (in characters) where it starts, and a string can map a
//! position inside its decoded text back to the file (through escapes). The LTM
//! needs this to say *where* a semantic problem is (an unknown key, a PKS syntax
//! error inside a precondition string), which `serde_json::Value` cannot.
//!
//! It reads RFC 8259 JSON, keeps object members in file order and keeps duplicate
//! keys (the document checker reports them; serde_json would silently keep the
//! last). Nesting is limited to [`MAX_DEPTH`]. It is a loader for hand-written
//! files, not a fast parser, and must never be used on a real-time path.

use core::fmt;

/// Deepest nesting of arrays and objects accepted.
pub const MAX_DEPTH: usize = 64;

/// A position in a text file: 1-based line and column, columns counted in characters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Pos {
    /// 1-based line.
    pub line: u32,
    /// 1-based column, in characters.
    pub column: u32,
}

impl Pos {
    /// The start of a file.
    pub const START: Pos = Pos { line: 1, column: 1 };
}

impl fmt::Display for Pos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// A JSON syntax error.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JsonError {
    /// Where.
    pub pos: Pos,
    /// What is wrong and what was expected.
    pub message: String,
}

/// A JSON value with the position of its first character.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// Where the value starts (the opening quote of a string, `{` of an object).
    pub pos: Pos,
    /// The value.
    pub value: Json,
}

/// A JSON value.
#[derive(Debug, Clone, PartialEq)]
pub enum Json {
    /// `null`.
    Null,
    /// `true` / `false`.
    Bool(bool),
    /// A number, kept as written.
    Number(Number),
    /// A string.
    String(JsonString),
    /// An array.
    Array(Vec<Node>),
    /// An object, members in file order, duplicates kept.
    Object(Vec<Member>),
}

/// One `"key": value` of an object.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    /// The decoded key.
    pub key: String,
    /// Where the key's opening quote is.
    pub key_pos: Pos,
    /// The value.
    pub value: Node,
}

/// A number as written in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Number {
    raw: String,
}

impl Number {
    /// The number as an integer, when it is written as one and fits.
    pub fn as_i64(&self) -> Option<i64> {
        self.raw.parse().ok()
    }

    /// The number as a float (every JSON number is one, possibly rounded).
    pub fn as_f64(&self) -> f64 {
        // The scanner accepted only the JSON number grammar, which Rust parses.
        self.raw.parse().unwrap_or(f64::NAN)
    }

    /// Whether it is written without fraction or exponent.
    pub fn is_integer(&self) -> bool {
        !self.raw.contains(['.', 'e', 'E'])
    }
}

/// A decoded string and where its characters came from.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonString {
    /// The decoded text.
    pub text: String,
    /// Position of the first character after the opening quote.
    content_pos: Pos,
    /// For each decoded character, how many source characters it took (1, 2 for
    /// `\n`, 6 for `\u00e9`, 12 for a surrogate pair).
    widths: Vec<u8>,
}

impl JsonString {
    /// Maps a 1-based line/column inside the decoded text (as a PKS parser reports
    /// it) to the file. Positions past the end map to the closing quote.
    pub fn source_pos(&self, line: u32, column: u32) -> Pos {
        let (mut decoded_line, mut decoded_column) = (1u32, 1u32);
        let mut source = self.content_pos;
        for (c, width) in self.text.chars().zip(&self.widths) {
            if decoded_line > line || (decoded_line == line && decoded_column >= column) {
                return source;
            }
            if c == '\n' {
                decoded_line += 1;
                decoded_column = 1;
            } else {
                decoded_column += 1;
            }
            // A valid JSON string has no raw line break, so the source stays on one line.
            source.column += u32::from(*width);
        }
        source
    }

    /// Number of lines of the decoded text (a text without `\n` has one).
    pub fn line_count(&self) -> u32 {
        1 + self.text.matches('\n').count() as u32
    }
}

impl Node {
    /// The members when this is an object.
    pub fn as_object(&self) -> Option<&[Member]> {
        match &self.value {
            Json::Object(members) => Some(members),
            _ => None,
        }
    }

    /// The items when this is an array.
    pub fn as_array(&self) -> Option<&[Node]> {
        match &self.value {
            Json::Array(items) => Some(items),
            _ => None,
        }
    }

    /// The string when this is one.
    pub fn as_string(&self) -> Option<&JsonString> {
        match &self.value {
            Json::String(s) => Some(s),
            _ => None,
        }
    }

    /// The decoded text when this is a string.
    pub fn as_str(&self) -> Option<&str> {
        self.as_string().map(|s| s.text.as_str())
    }

    /// A word for the kind of value, for messages ("a string", "an array").
    pub fn kind(&self) -> &'static str {
        match self.value {
            Json::Null => "null",
            Json::Bool(_) => "a boolean",
            Json::Number(_) => "a number",
            Json::String(_) => "a string",
            Json::Array(_) => "an array",
            Json::Object(_) => "an object",
        }
    }
}

/// Parses one JSON document (a single value, surrounded by whitespace only).
pub fn parse(src: &str) -> Result<Node, JsonError> {
    let mut reader = Reader { chars: src.chars().collect(), index: 0, pos: Pos::START };
    reader.skip_whitespace();
    let node = reader.value(0)?;
    reader.skip_whitespace();
    if reader.peek().is_some() {
        return Err(reader.error("expected end of document after the top-level value"));
    }
    Ok(node)
}

struct Reader {
    chars: Vec<char>,
    index: usize,
    pos: Pos,
}

impl Reader {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.index).copied()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.index += 1;
        if c == '\n' {
            self.pos.line += 1;
            self.pos.column = 1;
        } else {
            self.pos.column += 1;
        }
        Some(c)
    }

    fn error(&self, message: impl Into<String>) -> JsonError {
        JsonError { pos: self.pos, message: message.into() }
    }

    fn found(&self) -> String {
        match self.peek() {
            None => "end of file".to_owned(),
            Some(c) => format!("{c:?}"),
        }
    }

    fn skip_whitespace(&mut self) {
        while matches!(self.peek(), Some(' ' | '\t' | '\n' | '\r')) {
            self.bump();
        }
    }

    fn expect_word(&mut self, word: &str) -> Result<(), JsonError> {
        let start = self.pos;
        for expected in word.chars() {
            if self.peek() != Some(expected) {
                return Err(JsonError { pos: start, message: format!("expected a value, found {}", self.found()) });
            }
            self.bump();
        }
        Ok(())
    }

    fn value(&mut self, depth: usize) -> Result<Node, JsonError> {
        let pos = self.pos;
        let value = match self.peek() {
            Some('{') => self.object(depth)?,
            Some('[') => self.array(depth)?,
            Some('"') => Json::String(self.string()?),
            Some('t') => {
                self.expect_word("true")?;
                Json::Bool(true)
            }
            Some('f') => {
                self.expect_word("false")?;
                Json::Bool(false)
            }
            Some('n') => {
                self.expect_word("null")?;
                Json::Null
            }
            Some('-' | '0'..='9') => Json::Number(self.number()?),
            _ => return Err(self.error(format!("expected a value, found {}", self.found()))),
        };
        Ok(Node { pos, value })
    }

    fn nest(&self, depth: usize) -> Result<usize, JsonError> {
        if depth + 1 > MAX_DEPTH {
            return Err(self.error(format!("nesting deeper than {MAX_DEPTH} levels")));
        }
        Ok(depth + 1)
    }

    fn object(&mut self, depth: usize) -> Result<Json, JsonError> {
        let depth = self.nest(depth)?;
        self.bump(); // '{'
        let mut members = Vec::new();
        self.skip_whitespace();
        if self.peek() == Some('}') {
            self.bump();
            return Ok(Json::Object(members));
        }
        loop {
            self.skip_whitespace();
            if self.peek() != Some('"') {
                return Err(self.error(format!("expected a key in double quotes, found {}", self.found())));
            }
            let key_pos = self.pos;
            let key = self.string()?.text;
            self.skip_whitespace();
            if self.peek() != Some(':') {
                return Err(self.error(format!("expected ':' after key {key:?}, found {}", self.found())));
            }
            self.bump();
            self.skip_whitespace();
            let value = self.value(depth)?;
            members.push(Member { key, key_pos, value });
            self.skip_whitespace();
            match self.peek() {
                Some(',') => {
                    self.bump();
                    self.skip_whitespace();
                    if self.peek() == Some('}') {
                        return Err(self.error("trailing comma before '}'"));
                    }
                }
                Some('}') => {
                    self.bump();
                    return Ok(Json::Object(members));
                }
                _ => return Err(self.error(format!("expected ',' or '}}' in object, found {}", self.found()))),
            }
        }
    }

    fn array(&mut self, depth: usize) -> Result<Json, JsonError> {
        let depth = self.nest(depth)?;
        self.bump(); // '['
        let mut items = Vec::new();
        self.skip_whitespace();
        if self.peek() == Some(']') {
            self.bump();
            return Ok(Json::Array(items));
        }
        loop {
            self.skip_whitespace();
            items.push(self.value(depth)?);
            self.skip_whitespace();
            match self.peek() {
                Some(',') => {
                    self.bump();
                    self.skip_whitespace();
                    if self.peek() == Some(']') {
                        return Err(self.error("trailing comma before ']'"));
                    }
                }
                Some(']') => {
                    self.bump();
                    return Ok(Json::Array(items));
                }
                _ => return Err(self.error(format!("expected ',' or ']' in array, found {}", self.found()))),
            }
        }
    }

    fn hex4(&mut self) -> Result<u32, JsonError> {
        let mut code = 0;
        for _ in 0..4 {
            let digit = self.peek().and_then(|c| c.to_digit(16));
            let Some(digit) = digit else {
                return Err(self.error(format!("expected 4 hex digits after \\u, found {}", self.found())));
            };
            self.bump();
            code = code * 16 + digit;
        }
        Ok(code)
    }

    fn string(&mut self) -> Result<JsonString, JsonError> {
        self.bump(); // '"'
        let content_pos = self.pos;
        let mut text = String::new();
        let mut widths = Vec::new();
        loop {
            let start = self.index;
            let Some(c) = self.peek() else {
                return Err(self.error("unterminated string (missing closing '\"')"));
            };
            match c {
                '"' => {
                    self.bump();
                    return Ok(JsonString { text, content_pos, widths });
                }
                '\\' => {
                    self.bump();
                    let escaped = match self.peek() {
                        Some('"') => '"',
                        Some('\\') => '\\',
                        Some('/') => '/',
                        Some('b') => '\u{8}',
                        Some('f') => '\u{c}',
                        Some('n') => '\n',
                        Some('r') => '\r',
                        Some('t') => '\t',
                        Some('u') => {
                            self.bump();
                            let high = self.hex4()?;
                            let code = if (0xD800..0xDC00).contains(&high) {
                                if self.peek() != Some('\\') {
                                    return Err(self.error("expected a low surrogate \\uDC00-\\uDFFF after a high one"));
                                }
                                self.bump();
                                if self.peek() != Some('u') {
                                    return Err(self.error("expected a low surrogate \\uDC00-\\uDFFF after a high one"));
                                }
                                self.bump();
                                let low = self.hex4()?;
                                if !(0xDC00..0xE000).contains(&low) {
                                    return Err(self.error("expected a low surrogate \\uDC00-\\uDFFF after a high one"));
                                }
                                0x10000 + ((high - 0xD800) << 10) + (low - 0xDC00)
                            } else {
                                high
                            };
                            let Some(decoded) = char::from_u32(code) else {
                                return Err(self.error(format!("\\u{code:04x} is not a character")));
                            };
                            text.push(decoded);
                            widths.push((self.index - start) as u8);
                            continue;
                        }
                        _ => {
                            return Err(self.error(format!(
                                "invalid escape \\{}; expected one of \\\" \\\\ \\/ \\b \\f \\n \\r \\t \\uXXXX",
                                self.peek().map_or(String::new(), String::from)
                            )));
                        }
                    };
                    self.bump();
                    text.push(escaped);
                    widths.push(2);
                }
                c if (c as u32) < 0x20 => {
                    return Err(self.error(
                        "raw control character or line break inside a string: write \\n, or split a long \
                         text into an array of lines",
                    ));
                }
                c => {
                    self.bump();
                    text.push(c);
                    widths.push(1);
                }
            }
        }
    }

    fn number(&mut self) -> Result<Number, JsonError> {
        let start = self.index;
        if self.peek() == Some('-') {
            self.bump();
        }
        match self.peek() {
            Some('0') => {
                self.bump();
                if matches!(self.peek(), Some('0'..='9')) {
                    return Err(self.error("leading zeros are not allowed in JSON numbers"));
                }
            }
            Some('1'..='9') => {
                while matches!(self.peek(), Some('0'..='9')) {
                    self.bump();
                }
            }
            _ => return Err(self.error(format!("expected a digit, found {}", self.found()))),
        }
        if self.peek() == Some('.') {
            self.bump();
            if !matches!(self.peek(), Some('0'..='9')) {
                return Err(self.error(format!("expected a digit after '.', found {}", self.found())));
            }
            while matches!(self.peek(), Some('0'..='9')) {
                self.bump();
            }
        }
        if matches!(self.peek(), Some('e' | 'E')) {
            self.bump();
            if matches!(self.peek(), Some('+' | '-')) {
                self.bump();
            }
            if !matches!(self.peek(), Some('0'..='9')) {
                return Err(self.error(format!("expected a digit in the exponent, found {}", self.found())));
            }
            while matches!(self.peek(), Some('0'..='9')) {
                self.bump();
            }
        }
        Ok(Number { raw: self.chars[start..self.index].iter().collect() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(src: &str) -> JsonError {
        parse(src).unwrap_err()
    }

    #[test]
    fn values_and_keys_carry_their_positions() {
        let src = "{\n  \"name\": \"grasp\",\n  \"params\": [\"x\", 1.5, true, null]\n}";
        let root = parse(src).unwrap();
        let members = root.as_object().unwrap();
        assert_eq!(members[0].key, "name");
        assert_eq!(members[0].key_pos, Pos { line: 2, column: 3 });
        assert_eq!(members[0].value.pos, Pos { line: 2, column: 11 });
        let params = members[1].value.as_array().unwrap();
        assert_eq!(params[1].pos, Pos { line: 3, column: 19 });
        assert!(matches!(&params[1].value, Json::Number(n) if n.as_f64() == 1.5 && !n.is_integer()));
        assert_eq!(params[3].value, Json::Null);
    }

    #[test]
    fn duplicate_keys_are_kept_in_order() {
        let root = parse(r#"{"a": 1, "a": 2}"#).unwrap();
        let keys: Vec<&str> = root.as_object().unwrap().iter().map(|m| m.key.as_str()).collect();
        assert_eq!(keys, ["a", "a"]);
    }

    #[test]
    fn positions_inside_strings_map_through_escapes() {
        // decoded: `a\nbé` + `"x` : line 2 column 3 is the quote after é.
        let src = r#"  "a\nb\u00e9\"x""#;
        let root = parse(src).unwrap();
        let s = root.as_string().unwrap();
        assert_eq!(s.text, "a\nbé\"x");
        assert_eq!(s.source_pos(1, 1), Pos { line: 1, column: 4 });
        assert_eq!(s.source_pos(2, 1), Pos { line: 1, column: 7 }); // b
        assert_eq!(s.source_pos(2, 2), Pos { line: 1, column: 8 }); // \u00e9
        assert_eq!(s.source_pos(2, 3), Pos { line: 1, column: 14 }); // \"
        assert_eq!(s.source_pos(2, 4), Pos { line: 1, column: 16 }); // x
        assert_eq!(s.source_pos(9, 9), Pos { line: 1, column: 17 }); // closing quote
        assert_eq!(s.line_count(), 2);
    }

    #[test]
    fn surrogate_pairs_decode_to_one_character() {
        let root = parse(r#""\ud83d\ude00!""#).unwrap();
        let s = root.as_string().unwrap();
        assert_eq!(s.text, "😀!");
        assert_eq!(s.source_pos(1, 2), Pos { line: 1, column: 14 });
    }

    #[test]
    fn malformed_documents_say_where() {
        assert_eq!(err("{\"a\": 1,}").pos, Pos { line: 1, column: 9 });
        assert!(err("{\"a\": 1,}").message.contains("trailing comma"));
        assert_eq!(err("{\n  \"a\" 1}").pos, Pos { line: 2, column: 7 });
        assert!(err("\"abc").message.contains("unterminated"));
        assert!(err("\"line\nbreak\"").message.contains("array of lines"));
        assert!(err("[01]").message.contains("leading zeros"));
        assert!(err("[1.]").message.contains("after '.'"));
        assert!(err(r#""\x""#).message.contains("invalid escape"));
        assert!(err(r#""\ud800x""#).message.contains("low surrogate"));
        assert!(err("{} {}").message.contains("end of document"));
        assert!(err("").message.contains("expected a value"));
        assert!(err("[tru]").message.contains("expected a value"));
        assert!(err(&"[".repeat(MAX_DEPTH + 1)).message.contains("nesting"));
    }

    #[test]
    fn agrees_with_serde_json_on_values() {
        let src = r#"{"a": [1, -2.5e3, "x\ty", {"b": false}], "c": null}"#;
        let ours = parse(src).unwrap();
        let theirs: serde_json::Value = serde_json::from_str(src).unwrap();
        fn same(node: &Node, value: &serde_json::Value) -> bool {
            match (&node.value, value) {
                (Json::Null, serde_json::Value::Null) => true,
                (Json::Bool(a), serde_json::Value::Bool(b)) => a == b,
                (Json::Number(a), serde_json::Value::Number(b)) => Some(a.as_f64()) == b.as_f64(),
                (Json::String(a), serde_json::Value::String(b)) => &a.text == b,
                (Json::Array(a), serde_json::Value::Array(b)) => {
                    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(x, y))
                }
                (Json::Object(a), serde_json::Value::Object(b)) => {
                    a.len() == b.len() && a.iter().all(|m| b.get(&m.key).is_some_and(|v| same(&m.value, v)))
                }
                _ => false,
            }
        }
        assert!(same(&ours, &theirs));
    }
}
