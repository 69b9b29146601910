//! Lexer and recursive-descent parser for the PKS notation of the thesis.
//!
//! Grammar (informal):
//! ```text
//! formula  := conj ('|' conj)*
//! conj     := unary ('&' unary)*
//! unary    := ['!'] ('K' '(' lit ')' | 'Kw' '(' atom ')' | 'Kv' '(' term ')')
//!           | ('existsK' | 'forallK') '(' var (',' var)* ')' unary
//!           | '(' formula ')' | 'true'
//! lit      := '!' atom | term ('=' | '!=') term | atom
//! effects  := effect (',' effect)*
//! effect   := ('add' | 'del') '(' DB ',' item ')'
//!           | 'forallK' '(' vars ')' effect
//!           | '(' 'forallK' '(' vars ')' effect ')'
//!           | '(' formula '=>' effects ')'
//! header   := name ['(' [param (',' param)*] ')']      (action/rule header; param: '?x' or 'x')
//! step     := name ['(' [const (',' const)*] ')']      (plan step in PKS form)
//! ```
//! Errors carry the 1-based line and column relative to the parsed text.

use super::ast::{Atom, Db, Effect, EffectLit, Formula, Lit, Term};
use std::fmt;

/// A syntax error in PKS text, with its 1-based position relative to the source.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// 1-based line.
    pub line: u32,
    /// 1-based column (in characters).
    pub column: u32,
    /// What was expected and what was found.
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

impl std::error::Error for ParseError {}

impl ParseError {
    /// Shifts the position of an error found in a snippet that starts at
    /// `line:column` of a larger file.
    pub fn offset_by(mut self, line: u32, column: u32) -> Self {
        if self.line == 1 {
            self.column += column - 1;
        }
        self.line += line - 1;
        self
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Var(String),
    LParen,
    RParen,
    Comma,
    Amp,
    Pipe,
    Bang,
    Eq,
    Neq,
    Arrow,
    Eof,
}

impl fmt::Display for Tok {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Tok::Ident(s) => write!(f, "'{s}'"),
            Tok::Var(s) => write!(f, "'?{s}'"),
            Tok::LParen => f.write_str("'('"),
            Tok::RParen => f.write_str("')'"),
            Tok::Comma => f.write_str("','"),
            Tok::Amp => f.write_str("'&'"),
            Tok::Pipe => f.write_str("'|'"),
            Tok::Bang => f.write_str("'!'"),
            Tok::Eq => f.write_str("'='"),
            Tok::Neq => f.write_str("'!='"),
            Tok::Arrow => f.write_str("'=>'"),
            Tok::Eof => f.write_str("end of input"),
        }
    }
}

#[derive(Debug, Clone)]
struct Spanned {
    tok: Tok,
    line: u32,
    column: u32,
}

fn is_ident_start(c: char) -> bool {
    c.is_alphabetic() || c == '_'
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_' || c == '-'
}

fn lex(src: &str) -> Result<Vec<Spanned>, ParseError> {
    let chars: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let (mut line, mut col) = (1u32, 1u32);
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let (l0, c0) = (line, col);
        let err = |msg: String| ParseError { line: l0, column: c0, message: msg };
        if c == '\n' {
            line += 1;
            col = 1;
            i += 1;
            continue;
        }
        if c.is_whitespace() {
            i += 1;
            col += 1;
            continue;
        }
        if c == '#' {
            // Comment to end of line.
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
                col += 1;
            }
            continue;
        }
        let (tok, len) = match c {
            '(' => (Tok::LParen, 1),
            ')' => (Tok::RParen, 1),
            ',' => (Tok::Comma, 1),
            '&' => (Tok::Amp, 1),
            '|' => (Tok::Pipe, 1),
            '!' if chars.get(i + 1) == Some(&'=') => (Tok::Neq, 2),
            '!' => (Tok::Bang, 1),
            '=' if chars.get(i + 1) == Some(&'>') => (Tok::Arrow, 2),
            '=' => (Tok::Eq, 1),
            '?' => {
                let mut j = i + 1;
                while j < chars.len() && is_ident_char(chars[j]) {
                    j += 1;
                }
                if j == i + 1 {
                    return Err(err("expected a variable name after '?'".into()));
                }
                (Tok::Var(chars[i + 1..j].iter().collect()), j - i)
            }
            '$' => {
                let mut j = i + 1;
                while j < chars.len() && is_ident_char(chars[j]) {
                    j += 1;
                }
                let name: String = chars[i + 1..j].iter().collect();
                return Err(err(format!(
                    "expected a constant, found the unsubstituted placeholder '${name}' \
                     (substitute placeholders before parsing)"
                )));
            }
            c if is_ident_start(c) => {
                let mut j = i;
                while j < chars.len() && is_ident_char(chars[j]) {
                    j += 1;
                }
                (Tok::Ident(chars[i..j].iter().collect()), j - i)
            }
            other => return Err(err(format!("unexpected character '{other}'"))),
        };
        out.push(Spanned { tok, line, column: col });
        i += len;
        col += len as u32;
    }
    out.push(Spanned { tok: Tok::Eof, line, column: col });
    Ok(out)
}

struct Parser {
    toks: Vec<Spanned>,
    pos: usize,
}

type PResult<T> = Result<T, ParseError>;

impl Parser {
    fn new(src: &str) -> PResult<Self> {
        Ok(Parser { toks: lex(src)?, pos: 0 })
    }

    fn peek(&self) -> &Tok {
        &self.toks[self.pos].tok
    }

    fn peek_at(&self, k: usize) -> &Tok {
        &self.toks[(self.pos + k).min(self.toks.len() - 1)].tok
    }

    fn bump(&mut self) -> Tok {
        let t = self.toks[self.pos].tok.clone();
        if self.pos + 1 < self.toks.len() {
            self.pos += 1;
        }
        t
    }

    fn error(&self, expected: &str) -> ParseError {
        let s = &self.toks[self.pos];
        ParseError { line: s.line, column: s.column, message: format!("expected {expected}, found {}", s.tok) }
    }

    fn error_prev(&self, expected: &str) -> ParseError {
        let s = &self.toks[self.pos.saturating_sub(1)];
        ParseError { line: s.line, column: s.column, message: format!("expected {expected}") }
    }

    fn expect(&mut self, tok: Tok, expected: &str) -> PResult<()> {
        if *self.peek() == tok {
            self.bump();
            Ok(())
        } else {
            Err(self.error(expected))
        }
    }

    fn formula(&mut self) -> PResult<Formula> {
        let first = self.conj()?;
        if *self.peek() != Tok::Pipe {
            return Ok(first);
        }
        let mut items = vec![first];
        while *self.peek() == Tok::Pipe {
            self.bump();
            items.push(self.conj()?);
        }
        Ok(Formula::Or(items))
    }

    fn conj(&mut self) -> PResult<Formula> {
        let first = self.unary()?;
        if *self.peek() != Tok::Amp {
            return Ok(first);
        }
        let mut items = vec![first];
        while *self.peek() == Tok::Amp {
            self.bump();
            items.push(self.unary()?);
        }
        Ok(Formula::And(items))
    }

    fn unary(&mut self) -> PResult<Formula> {
        match self.peek().clone() {
            Tok::Bang => {
                self.bump();
                match self.peek().clone() {
                    Tok::Ident(s) if s == "K" => {
                        self.bump();
                        Ok(Formula::NotK(self.paren_lit()?))
                    }
                    Tok::Ident(s) if s == "Kw" => {
                        self.bump();
                        Ok(Formula::NotKw(self.paren_atom("Kw")?))
                    }
                    Tok::Ident(s) if s == "Kv" => {
                        self.bump();
                        Ok(Formula::NotKv(self.paren_term("Kv")?))
                    }
                    _ => Err(self.error("'K', 'Kw' or 'Kv' after '!'")),
                }
            }
            Tok::Ident(s) => match s.as_str() {
                "K" => {
                    self.bump();
                    Ok(Formula::K(self.paren_lit()?))
                }
                "Kw" => {
                    self.bump();
                    Ok(Formula::Kw(self.paren_atom("Kw")?))
                }
                "Kv" => {
                    self.bump();
                    Ok(Formula::Kv(self.paren_term("Kv")?))
                }
                "true" => {
                    self.bump();
                    Ok(Formula::True)
                }
                "existsK" | "forallK" => {
                    self.bump();
                    let vars = self.quant_vars(&s)?;
                    let body = Box::new(self.unary()?);
                    Ok(if s == "existsK" { Formula::ExistsK(vars, body) } else { Formula::ForallK(vars, body) })
                }
                _ => Err(self.error("a knowledge query (K(...), !K(...), Kw(...), Kv(...), existsK, forallK or '(')")),
            },
            Tok::LParen => {
                self.bump();
                let f = self.formula()?;
                self.expect(Tok::RParen, "')' to close the parenthesised formula")?;
                Ok(f)
            }
            _ => Err(self.error("a knowledge query (K(...), !K(...), Kw(...), Kv(...), existsK, forallK or '(')")),
        }
    }

    fn quant_vars(&mut self, q: &str) -> PResult<Vec<String>> {
        self.expect(Tok::LParen, &format!("'(' after '{q}'"))?;
        let mut vars = Vec::new();
        loop {
            match self.bump_var() {
                Some(v) => vars.push(v),
                None => return Err(self.error(&format!("a variable ('?name') in '{q}(...)'"))),
            }
            match self.peek() {
                Tok::Comma => {
                    self.bump();
                }
                Tok::RParen => {
                    self.bump();
                    return Ok(vars);
                }
                _ => return Err(self.error(&format!("',' or ')' after the variables of '{q}'"))),
            }
        }
    }

    fn bump_var(&mut self) -> Option<String> {
        if let Tok::Var(v) = self.peek().clone() {
            self.bump();
            Some(v)
        } else {
            None
        }
    }

    fn paren_lit(&mut self) -> PResult<Lit> {
        self.expect(Tok::LParen, "'(' after 'K'")?;
        let lit = self.lit()?;
        self.expect(Tok::RParen, "')' to close 'K('")?;
        Ok(lit)
    }

    fn paren_atom(&mut self, what: &str) -> PResult<Atom> {
        self.expect(Tok::LParen, &format!("'(' after '{what}'"))?;
        let a = self.atom()?;
        self.expect(Tok::RParen, &format!("')' to close '{what}('"))?;
        Ok(a)
    }

    fn paren_term(&mut self, what: &str) -> PResult<Term> {
        self.expect(Tok::LParen, &format!("'(' after '{what}'"))?;
        let t = self.term()?;
        self.expect(Tok::RParen, &format!("')' to close '{what}('"))?;
        Ok(t)
    }

    fn lit(&mut self) -> PResult<Lit> {
        if *self.peek() == Tok::Bang {
            self.bump();
            return Ok(Lit::Neg(self.atom()?));
        }
        let lhs = match self.peek().clone() {
            Tok::Var(v) => {
                self.bump();
                Term::Var(v)
            }
            Tok::Ident(name) => {
                self.bump();
                if *self.peek() == Tok::LParen {
                    let args = self.args()?;
                    match self.peek() {
                        Tok::Eq | Tok::Neq => {
                            if args.is_empty() {
                                Term::Name(name)
                            } else {
                                Term::App(name, args)
                            }
                        }
                        _ => return Ok(Lit::Pos(Atom { pred: name, args })),
                    }
                } else if matches!(self.peek(), Tok::Eq | Tok::Neq) {
                    Term::Name(name)
                } else {
                    return Ok(Lit::Pos(Atom { pred: name, args: vec![] }));
                }
            }
            _ => return Err(self.error("a fact, '!fact' or an equality inside 'K(...)'")),
        };
        match self.peek() {
            Tok::Eq => {
                self.bump();
                Ok(Lit::Eq(lhs, self.term()?))
            }
            Tok::Neq => {
                self.bump();
                Ok(Lit::Neq(lhs, self.term()?))
            }
            _ => Err(self.error("'=' or '!=' after the term")),
        }
    }

    fn term(&mut self) -> PResult<Term> {
        match self.peek().clone() {
            Tok::Var(v) => {
                self.bump();
                Ok(Term::Var(v))
            }
            Tok::Ident(name) => {
                self.bump();
                if *self.peek() == Tok::LParen {
                    let args = self.args()?;
                    if args.is_empty() { Ok(Term::Name(name)) } else { Ok(Term::App(name, args)) }
                } else {
                    Ok(Term::Name(name))
                }
            }
            _ => Err(self.error("a term (a '?variable', a constant or a function)")),
        }
    }

    fn simple_term(&mut self) -> PResult<Term> {
        match self.peek().clone() {
            Tok::Var(v) => {
                self.bump();
                Ok(Term::Var(v))
            }
            Tok::Ident(name) => {
                self.bump();
                Ok(Term::Name(name))
            }
            _ => Err(self.error("an argument (a '?variable' or a constant)")),
        }
    }

    fn args(&mut self) -> PResult<Vec<Term>> {
        self.expect(Tok::LParen, "'('")?;
        let mut args = Vec::new();
        if *self.peek() == Tok::RParen {
            self.bump();
            return Ok(args);
        }
        loop {
            args.push(self.simple_term()?);
            match self.peek() {
                Tok::Comma => {
                    self.bump();
                }
                Tok::RParen => {
                    self.bump();
                    return Ok(args);
                }
                _ => return Err(self.error("')' after predicate arguments")),
            }
        }
    }

    fn atom(&mut self) -> PResult<Atom> {
        match self.peek().clone() {
            Tok::Ident(pred) => {
                self.bump();
                let args = if *self.peek() == Tok::LParen { self.args()? } else { vec![] };
                Ok(Atom { pred, args })
            }
            _ => Err(self.error("a predicate name")),
        }
    }

    fn effects(&mut self) -> PResult<Vec<Effect>> {
        let mut out = vec![self.effect()?];
        while *self.peek() == Tok::Comma {
            self.bump();
            out.push(self.effect()?);
        }
        Ok(out)
    }

    fn effect(&mut self) -> PResult<Effect> {
        match self.peek().clone() {
            Tok::Ident(s) if s == "add" || s == "del" => {
                self.bump();
                self.expect(Tok::LParen, &format!("'(' after '{s}'"))?;
                let db = match self.peek().clone() {
                    Tok::Ident(d) => match d.as_str() {
                        "Kf" => Db::Kf,
                        "Kw" => Db::Kw,
                        "Kv" => Db::Kv,
                        "Kx" => Db::Kx,
                        _ => return Err(self.error("a database name (Kf, Kw, Kv or Kx)")),
                    },
                    _ => return Err(self.error("a database name (Kf, Kw, Kv or Kx)")),
                };
                self.bump();
                self.expect(Tok::Comma, &format!("',' after the database name in '{s}(...)'"))?;
                let item = self.effect_item(db)?;
                self.expect(Tok::RParen, &format!("')' to close '{s}('"))?;
                Ok(if s == "add" { Effect::Add(db, item) } else { Effect::Del(db, item) })
            }
            Tok::Ident(s) if s == "forallK" => {
                self.bump();
                let vars = self.quant_vars("forallK")?;
                Ok(Effect::ForallK(vars, Box::new(self.effect()?)))
            }
            Tok::LParen => {
                let start = self.pos;
                if self.peek_at(1) == &Tok::Ident("forallK".into()) {
                    self.bump();
                    self.bump();
                    let quantified = self.quant_vars("forallK").and_then(|vars| {
                        let body = self.effect()?;
                        self.expect(Tok::RParen, "')' to close the quantified effect")?;
                        Ok(Effect::ForallK(vars, Box::new(body)))
                    });
                    match quantified {
                        Ok(e) => return Ok(e),
                        Err(e1) => {
                            self.pos = start;
                            return self
                                .conditional()
                                .map_err(|e2| if (e1.line, e1.column) > (e2.line, e2.column) { e1 } else { e2 });
                        }
                    }
                }
                self.conditional()
            }
            _ => Err(self.error("an effect (add(...), del(...), '(condition => effect)' or '(forallK(...) effect)')")),
        }
    }

    fn conditional(&mut self) -> PResult<Effect> {
        self.expect(Tok::LParen, "'('")?;
        let cond = self.formula()?;
        self.expect(Tok::Arrow, "'=>' after the condition of a conditional effect")?;
        let effs = self.effects()?;
        self.expect(Tok::RParen, "')' to close the conditional effect")?;
        Ok(Effect::When(cond, effs))
    }

    fn effect_item(&mut self, db: Db) -> PResult<EffectLit> {
        match db {
            Db::Kf => {
                if *self.peek() == Tok::Bang {
                    self.bump();
                    return Ok(EffectLit::NotAtom(self.atom()?));
                }
                match self.lit()? {
                    Lit::Pos(a) => Ok(EffectLit::Atom(a)),
                    Lit::Eq(l, r) => Ok(EffectLit::Assign(l, r)),
                    Lit::Neg(a) => Ok(EffectLit::NotAtom(a)),
                    Lit::Neq(..) => Err(self.error_prev("a fact or a function assignment 'f = v' (not '!=') in Kf")),
                }
            }
            Db::Kw => Ok(EffectLit::Atom(self.atom()?)),
            Db::Kv => Ok(EffectLit::Function(self.term()?)),
            Db::Kx => {
                let mut atoms = vec![self.atom()?];
                while *self.peek() == Tok::Pipe {
                    self.bump();
                    atoms.push(self.atom()?);
                }
                Ok(EffectLit::Exclusive(atoms))
            }
        }
    }

    /// `name` or `name(arg, ...)` (an action header or a plan step), each
    /// argument read by `arg`; `what` describes the expected name.
    fn call(&mut self, what: &str, arg: fn(&mut Self) -> PResult<String>) -> PResult<(String, Vec<String>)> {
        let Tok::Ident(name) = self.peek().clone() else { return Err(self.error(what)) };
        self.bump();
        let mut args = Vec::new();
        if *self.peek() != Tok::LParen {
            return Ok((name, args));
        }
        self.bump();
        if *self.peek() == Tok::RParen {
            self.bump();
            return Ok((name, args));
        }
        loop {
            args.push(arg(self)?);
            match self.peek() {
                Tok::Comma => {
                    self.bump();
                }
                Tok::RParen => {
                    self.bump();
                    return Ok((name, args));
                }
                _ => return Err(self.error(&format!("',' or ')' after an argument of '{name}'"))),
            }
        }
    }

    /// A parameter of an action header: `?name`, or `name` as in [`ActionDef::parse`](super::ActionDef::parse).
    fn parameter(&mut self) -> PResult<String> {
        match self.peek().clone() {
            Tok::Var(v) | Tok::Ident(v) => {
                self.bump();
                Ok(v)
            }
            _ => Err(self.error("a parameter ('?name')")),
        }
    }

    /// An argument of a plan step: a constant.
    fn constant(&mut self) -> PResult<String> {
        match self.peek().clone() {
            Tok::Ident(c) => {
                self.bump();
                Ok(c)
            }
            Tok::Var(_) => Err(self.error("a constant (plan steps are ground)")),
            _ => Err(self.error("a constant")),
        }
    }

    fn expect_eof(&self, what: &str) -> PResult<()> {
        if *self.peek() == Tok::Eof { Ok(()) } else { Err(self.error(what)) }
    }
}

/// Parses a PKS formula (precondition, goal, condition).
///
/// ```
/// let f = spoac_planner::pks::parse_formula("K(isHand(?h)) & !K(onTopOf(?y, ?x))").unwrap();
/// assert_eq!(f.to_string(), "K(isHand(?h)) & !K(onTopOf(?y, ?x))");
/// ```
pub fn parse_formula(src: &str) -> Result<Formula, ParseError> {
    let mut p = Parser::new(src)?;
    let f = p.formula()?;
    p.expect_eof("'&', '|' or end of formula")?;
    Ok(f)
}

/// Parses a comma-separated PKS effect list.
///
/// ```
/// let e = spoac_planner::pks::parse_effects("add(Kf, handEmpty(?h)), del(Kf, inHand(?x, ?h))").unwrap();
/// assert_eq!(e.len(), 2);
/// ```
pub fn parse_effects(src: &str) -> Result<Vec<Effect>, ParseError> {
    let mut p = Parser::new(src)?;
    if *p.peek() == Tok::Eof {
        return Ok(Vec::new());
    }
    let e = p.effects()?;
    p.expect_eof("',' or end of effect list")?;
    Ok(e)
}

/// Parses an action or rule header `name(?a, ?b)` or `name` into the name
/// and the parameter names (without `?`); `keyword` (`action`, `rule`) names
/// the header in messages.
pub(crate) fn parse_signature(src: &str, keyword: &str) -> Result<(String, Vec<String>), ParseError> {
    let mut p = Parser::new(src)?;
    let signature = p.call(&format!("a name after '{keyword}'"), Parser::parameter)?;
    p.expect_eof(&format!("end of the '{keyword}' header"))?;
    Ok(signature)
}

/// Parses a ground call `name(a, b)`, `name()` or `name` (a plan step in PKS
/// form) into the name and the constant arguments.
pub(crate) fn parse_ground_call(src: &str) -> Result<(String, Vec<String>), ParseError> {
    let mut p = Parser::new(src)?;
    let call = p.call("an action name", Parser::constant)?;
    p.expect_eof("end of the step")?;
    Ok(call)
}

/// Replaces every `$NAME` placeholder with its constant (`$CUP` → `cup1`).
///
/// Fails with the name of the first placeholder that has no binding.
pub fn substitute_placeholders(src: &str, bindings: &[(&str, &str)]) -> Result<String, ParseError> {
    let mut out = String::with_capacity(src.len());
    let chars: Vec<char> = src.chars().collect();
    let (mut line, mut col) = (1u32, 1u32);
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c == '$' {
            let mut j = i + 1;
            while j < chars.len() && is_ident_char(chars[j]) {
                j += 1;
            }
            let name: String = chars[i + 1..j].iter().collect();
            match bindings.iter().find(|(n, _)| *n == name) {
                Some((_, v)) => out.push_str(v),
                None => {
                    return Err(ParseError {
                        line,
                        column: col,
                        message: format!("no binding for placeholder '${name}'"),
                    });
                }
            }
            col += (j - i) as u32;
            i = j;
            continue;
        }
        if c == '\n' {
            line += 1;
            col = 1;
        } else {
            col += 1;
        }
        out.push(c);
        i += 1;
    }
    Ok(out)
}
