//! PKS domains (actions and update rules built from PKS text) and the
//! domain/task file format.
//!
//! File format (line based; `#` starts a comment; a header starts in column 1,
//! field text may continue on indented lines):
//! ```text
//! domain armar3-kitchen
//! functions robotLocation            # optional: 0-ary or n-ary function symbols
//! action move(?l1, ?l2)
//! pre:  K(isLocation(?l1)) & K(isLocation(?l2)) & K(?l1 != ?l2) & K(robotLocation = ?l1)
//! eff:  add(Kf, robotLocation = ?l2)
//! rule fragile                       # domain update rule; free variables are universal
//! eff:  (K(dropped(?x)) & K(broken(?x)) => add(Kf, fragile(?x)))
//! ```
//! A task file:
//! ```text
//! task cup1-applejuice
//! bind CUP = cup1                    # $CUP in init/goal becomes cup1
//! constants DeliverNode              # extra constants (optional)
//! lcw objLocation                    # closed-world predicates (optional)
//! init: K(isHand(rightHand)) & K(robotLocation = Sideboard) & K(!objOpen(Fridge))
//! kx:   K(at(a)) | K(at(b))           # an exclusive set (optional, repeatable)
//! goal: K(objLocation($CUP, Sideboard))
//! ```

use super::ast::{Db, Effect, EffectLit, Formula, Lit, Term};
use super::parser::{ParseError, parse_effects, parse_formula, parse_signature, substitute_placeholders};
use super::state::{Ground, KnowledgeState};
use std::collections::BTreeSet;

/// A PKS action (the planning part of an OAC).
#[derive(Debug, Clone, PartialEq)]
pub struct ActionDef {
    /// Name, e.g. `grasp`.
    pub name: String,
    /// Parameter names without `?`.
    pub params: Vec<String>,
    /// Precondition.
    pub precondition: Formula,
    /// Effects.
    pub effects: Vec<Effect>,
}

/// Building an action from text failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ActionError {
    /// The precondition text does not parse.
    #[error("action {action}: precondition: {source}")]
    Precondition {
        /// Action name.
        action: String,
        /// The syntax error.
        source: ParseError,
    },
    /// The effect text does not parse.
    #[error("action {action}: effect: {source}")]
    Effect {
        /// Action name.
        action: String,
        /// The syntax error.
        source: ParseError,
    },
    /// A parameter is not a valid name.
    #[error("action {action}: invalid parameter name '{param}'")]
    BadParameter {
        /// Action name.
        action: String,
        /// The parameter.
        param: String,
    },
}

impl ActionDef {
    /// Builds an action from PKS text. Parameters may be written `l` or `?l`.
    pub fn parse(name: &str, params: &[&str], precondition: &str, effects: &str) -> Result<Self, ActionError> {
        let mut ps = Vec::new();
        for p in params {
            let p = p.trim().trim_start_matches('?');
            if p.is_empty() || !p.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '-') {
                return Err(ActionError::BadParameter { action: name.to_string(), param: p.to_string() });
            }
            ps.push(p.to_string());
        }
        let precondition = if precondition.trim().is_empty() {
            Formula::True
        } else {
            parse_formula(precondition)
                .map_err(|source| ActionError::Precondition { action: name.to_string(), source })?
        };
        let effects =
            parse_effects(effects).map_err(|source| ActionError::Effect { action: name.to_string(), source })?;
        Ok(ActionDef { name: name.to_string(), params: ps, precondition, effects })
    }
}

/// A domain-specific update rule: effects applied after every action until
/// nothing changes; free variables are universally quantified.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateRule {
    /// Name (for messages).
    pub name: String,
    /// Usually conditional effects `(cond => effect)`.
    pub effects: Vec<Effect>,
}

/// A PKS planning domain.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Domain {
    /// Name.
    pub name: String,
    /// Actions.
    pub actions: Vec<ActionDef>,
    /// Update rules.
    pub rules: Vec<UpdateRule>,
    /// Declared function symbols (assigned ones are found automatically).
    pub functions: BTreeSet<String>,
    /// Declared constants (constants in formulas are found automatically).
    pub constants: BTreeSet<String>,
}

impl Domain {
    /// An empty domain.
    pub fn new(name: &str) -> Self {
        Domain { name: name.to_string(), ..Default::default() }
    }

    /// Adds an action.
    pub fn add_action(&mut self, a: ActionDef) -> &mut Self {
        self.actions.push(a);
        self
    }

    /// The action called `name`.
    pub fn action(&self, name: &str) -> Option<&ActionDef> {
        self.actions.iter().find(|a| a.name == name)
    }

    /// The predicates some action senses (`add(Kw, p(…))`, also inside a
    /// conditional or `forallK` effect): what a robot observes of them, false
    /// included, is knowledge a contingent plan branches on.
    ///
    /// ```
    /// use spoac_planner::pks::parse_domain;
    /// let d = parse_domain("action look(?d)\npre: K(door(?d))\neff: add(Kw, open(?d))").unwrap();
    /// assert_eq!(d.sensed_predicates().into_iter().collect::<Vec<_>>(), ["open"]);
    /// ```
    pub fn sensed_predicates(&self) -> BTreeSet<&str> {
        fn walk<'a>(effect: &'a Effect, into: &mut BTreeSet<&'a str>) {
            match effect {
                Effect::Add(Db::Kw, EffectLit::Atom(a)) => {
                    into.insert(a.pred.as_str());
                }
                Effect::When(_, effects) => effects.iter().for_each(|e| walk(e, into)),
                Effect::ForallK(_, effect) => walk(effect, into),
                _ => {}
            }
        }
        let mut sensed = BTreeSet::new();
        for effect in self.actions.iter().flat_map(|a| &a.effects) {
            walk(effect, &mut sensed);
        }
        sensed
    }
}

/// A parsed task file: initial knowledge and goal.
#[derive(Debug, Clone, PartialEq)]
pub struct PksTask {
    /// Name.
    pub name: String,
    /// Initial knowledge state.
    pub state: KnowledgeState,
    /// Goal.
    pub goal: Formula,
}

/// A domain or task file is malformed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// A PKS snippet does not parse; the position is file-relative.
    #[error("{line}:{column}: {message}")]
    Syntax {
        /// 1-based line in the file.
        line: u32,
        /// 1-based column.
        column: u32,
        /// What was expected.
        message: String,
    },
    /// The `init:` section is not ground knowledge; the position is where
    /// the section's formula starts.
    #[error("{line}:{column}: {source}")]
    Init {
        /// 1-based line in the file.
        line: u32,
        /// 1-based column.
        column: u32,
        /// The conjunct that is not ground knowledge.
        source: InitError,
    },
}

impl From<ParseError> for FileError {
    fn from(e: ParseError) -> Self {
        FileError::Syntax { line: e.line, column: e.column, message: e.message }
    }
}

fn syntax(line: u32, column: u32, message: impl Into<String>) -> FileError {
    FileError::Syntax { line, column, message: message.into() }
}

/// A header line and the field text that follows it.
struct Section {
    keyword: String,
    /// Text after the keyword on the header line.
    rest: String,
    line: u32,
    /// Column where `rest` starts.
    rest_col: u32,
    /// Header rest plus continuation lines, newline-separated (for fields).
    body: String,
}

const KEYWORDS: &[&str] = &[
    "domain",
    "functions",
    "constants",
    "action",
    "rule",
    "pre:",
    "eff:",
    "task",
    "bind",
    "lcw",
    "init:",
    "kx:",
    "goal:",
];

fn sections(src: &str) -> Result<Vec<Section>, FileError> {
    let mut out: Vec<Section> = Vec::new();
    for (i, raw) in src.lines().enumerate() {
        let line_no = i as u32 + 1;
        let starts_at_col1 = raw.chars().next().is_some_and(|c| !c.is_whitespace());
        let trimmed = raw.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            if let Some(last) = out.last_mut() {
                last.body.push('\n');
            }
            continue;
        }
        if starts_at_col1 {
            let kw_end = raw.find(|c: char| c.is_whitespace()).unwrap_or(raw.len());
            let mut kw = &raw[..kw_end];
            // `pre:text` without a space.
            let mut rest_start = kw_end;
            if let Some(p) = kw.find(':') {
                kw = &raw[..p + 1];
                rest_start = p + 1;
            }
            if !KEYWORDS.contains(&kw) {
                return Err(syntax(
                    line_no,
                    1,
                    format!("expected a section keyword ({}), found '{kw}'", KEYWORDS.join(", ")),
                ));
            }
            let rest = &raw[rest_start..];
            let lead = rest.len() - rest.trim_start().len();
            let rest_col = raw[..rest_start + lead].chars().count() as u32 + 1;
            let rest = rest.trim_start();
            out.push(Section {
                keyword: kw.to_string(),
                rest: strip_comment(rest).trim_end().to_string(),
                line: line_no,
                rest_col,
                body: rest.to_string(),
            });
        } else {
            match out.last_mut() {
                Some(last) if last.keyword.ends_with(':') => {
                    last.body.push('\n');
                    last.body.push_str(raw);
                }
                _ => return Err(syntax(line_no, 1, "expected a section keyword in column 1, found an indented line")),
            }
        }
    }
    Ok(out)
}

fn strip_comment(s: &str) -> &str {
    s.split('#').next().unwrap_or("")
}

fn field<T>(
    s: &Section,
    bindings: &[(&str, &str)],
    parse: impl Fn(&str) -> Result<T, ParseError>,
) -> Result<T, FileError> {
    let text = if bindings.is_empty() {
        s.body.clone()
    } else {
        substitute_placeholders(&s.body, bindings).map_err(|e| FileError::from(e.offset_by(s.line, s.rest_col)))?
    };
    parse(&text).map_err(|e| e.offset_by(s.line, s.rest_col).into())
}

/// The name and parameters of an `action` or `rule` header.
fn signature(s: &Section) -> Result<(String, Vec<String>), FileError> {
    parse_signature(&s.rest, &s.keyword).map_err(|e| e.offset_by(s.line, s.rest_col).into())
}

/// Parses a domain file.
pub fn parse_domain(src: &str) -> Result<Domain, FileError> {
    let mut d = Domain::default();
    let secs = sections(src)?;
    let mut i = 0;
    while i < secs.len() {
        let s = &secs[i];
        match s.keyword.as_str() {
            "domain" => d.name = s.rest.clone(),
            "functions" => {
                d.functions.extend(s.rest.split_whitespace().map(|w| w.split('/').next().unwrap_or(w).to_string()))
            }
            "constants" => d.constants.extend(s.rest.split_whitespace().map(str::to_string)),
            "action" | "rule" => {
                let (name, params) = signature(s)?;
                let mut pre = Formula::True;
                let mut eff = Vec::new();
                while i + 1 < secs.len() && (secs[i + 1].keyword == "pre:" || secs[i + 1].keyword == "eff:") {
                    i += 1;
                    let f = &secs[i];
                    if f.keyword == "pre:" {
                        pre = field(f, &[], parse_formula)?;
                    } else {
                        eff = field(f, &[], parse_effects)?;
                    }
                }
                if s.keyword == "action" {
                    d.actions.push(ActionDef { name, params, precondition: pre, effects: eff });
                } else {
                    if pre != Formula::True {
                        eff = vec![Effect::When(pre, eff)];
                    }
                    d.rules.push(UpdateRule { name, effects: eff });
                }
            }
            other => {
                return Err(syntax(
                    s.line,
                    1,
                    format!("expected 'action', 'rule', 'functions' or 'constants', found '{other}'"),
                ));
            }
        }
        i += 1;
    }
    Ok(d)
}

/// Parses a task file.
pub fn parse_task(src: &str) -> Result<PksTask, FileError> {
    let secs = sections(src)?;
    let mut binds: Vec<(String, String)> = Vec::new();
    for s in &secs {
        if s.keyword == "bind" {
            let mut it = s.rest.splitn(2, '=');
            let (n, v) = (it.next().unwrap_or("").trim(), it.next().unwrap_or("").trim());
            if n.is_empty() || v.is_empty() {
                return Err(syntax(s.line, s.rest_col, "expected 'bind NAME = constant'"));
            }
            binds.push((n.trim_start_matches('$').to_string(), v.to_string()));
        }
    }
    let b: Vec<(&str, &str)> = binds.iter().map(|(a, c)| (a.as_str(), c.as_str())).collect();
    let mut task = PksTask { name: String::new(), state: KnowledgeState::new(), goal: Formula::True };
    let mut have_goal = false;
    for s in &secs {
        match s.keyword.as_str() {
            "task" => task.name = s.rest.clone(),
            "bind" => {}
            "constants" => s.rest.split_whitespace().for_each(|c| task.state.add_constant(c)),
            "functions" => s.rest.split_whitespace().for_each(|c| task.state.declare_function(c)),
            "lcw" => s.rest.split_whitespace().for_each(|c| task.state.set_closed_world(c)),
            "init:" => {
                let f = field(s, &b, parse_formula)?;
                init_from_formula(&mut task.state, &f).map_err(|source| FileError::Init {
                    line: s.line,
                    column: s.rest_col,
                    source,
                })?;
            }
            "kx:" => {
                let f = field(s, &b, parse_formula)?;
                let members = match &f {
                    Formula::Or(items) => items
                        .iter()
                        .map(|i| match i {
                            Formula::K(Lit::Pos(a)) => ground_atom(a),
                            _ => None,
                        })
                        .collect::<Option<Vec<_>>>(),
                    _ => None,
                };
                let members = members
                    .ok_or_else(|| syntax(s.line, s.rest_col, "expected 'K(p(a)) | K(p(b)) | ...' (ground facts)"))?;
                task.state.add_exclusive(members);
            }
            "goal:" => {
                task.goal = field(s, &b, parse_formula)?;
                have_goal = true;
            }
            other => {
                return Err(syntax(
                    s.line,
                    1,
                    format!("expected a task section (task, bind, constants, lcw, init:, kx:, goal:), found '{other}'"),
                ));
            }
        }
    }
    if !have_goal {
        return Err(syntax(1, 1, "expected a 'goal:' section in the task file"));
    }
    Ok(task)
}

fn ground_term_name(t: &Term) -> Option<String> {
    match t {
        Term::Name(n) => Some(n.clone()),
        _ => None,
    }
}

fn ground_atom(a: &super::ast::Atom) -> Option<Ground> {
    Some(Ground { name: a.pred.clone(), args: a.args.iter().map(ground_term_name).collect::<Option<_>>()? })
}

/// A formula cannot describe an initial knowledge state.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum InitError {
    /// A conjunct is not ground knowledge of one of the accepted forms.
    #[error("expected ground K(fact), K(!fact), K(f = c), Kw(fact) or Kv(f) in the initial state, found {conjunct}")]
    NotGroundKnowledge {
        /// The offending conjunct, printed in PKS notation.
        conjunct: String,
    },
}

/// Fills a state from a conjunction of ground `K(…)`, `Kw(…)`, `Kv(…)`; on
/// failure the error prints the first conjunct that is not of these forms.
pub fn init_from_formula(state: &mut KnowledgeState, f: &Formula) -> Result<(), InitError> {
    let bad = |f: &Formula| InitError::NotGroundKnowledge { conjunct: f.to_string() };
    match f {
        Formula::True => {}
        Formula::And(items) => {
            for i in items {
                init_from_formula(state, i)?;
            }
        }
        Formula::K(Lit::Pos(a)) | Formula::K(Lit::Neg(a)) => {
            let g = ground_atom(a).ok_or_else(|| bad(f))?;
            let args: Vec<&str> = g.args.iter().map(String::as_str).collect();
            state.set_fact(&g.name, &args, matches!(f, Formula::K(Lit::Pos(_))));
        }
        Formula::K(Lit::Eq(lhs, rhs)) => {
            let value = ground_term_name(rhs).ok_or_else(|| bad(f))?;
            let (name, args) = match lhs {
                Term::Name(n) => (n.clone(), vec![]),
                Term::App(n, args) => {
                    (n.clone(), args.iter().map(ground_term_name).collect::<Option<Vec<_>>>().ok_or_else(|| bad(f))?)
                }
                Term::Var(_) => return Err(bad(f)),
            };
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            state.set_function(&name, &args, &value);
        }
        Formula::Kw(a) => {
            let g = ground_atom(a).ok_or_else(|| bad(f))?;
            let args: Vec<&str> = g.args.iter().map(String::as_str).collect();
            state.add_kw(&g.name, &args);
        }
        Formula::Kv(t) => {
            let (name, args) = match t {
                Term::Name(n) => (n.clone(), vec![]),
                Term::App(n, args) => {
                    (n.clone(), args.iter().map(ground_term_name).collect::<Option<Vec<_>>>().ok_or_else(|| bad(f))?)
                }
                Term::Var(_) => return Err(bad(f)),
            };
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            state.add_kv(&name, &args);
        }
        _ => return Err(bad(f)),
    }
    Ok(())
}
