//! PDDL front end: domain and problem files compiled to the same grounded task
//! as PKS, plus planning and validation.
//!
//! Supported: STRIPS, `:typing` with type hierarchies, `:negative-preconditions`,
//! `:equality`, `or`/`imply`/`exists`/`forall` in conditions, `forall` and `when`
//! in effects, `:action-costs` (`(increase (total-cost) N)` or a static cost
//! function, with `(:metric minimize (total-cost))`). Not supported (clear
//! error): `:derived`, durative actions, other numeric fluents, `either` types.
//! Names are case-insensitive and printed in lower case.

use crate::ground::GroundError;
use crate::ir::{Cond, CostExpr, Dialect, GAtom, LAtom, LEff, LTerm, ObjId, PredKind, Schema, Task, TypeId};
use crate::plan::{Plan, PlanOutcome, PlanStep, plan_task};
use crate::search::SearchConfig;
use crate::validate::ValidationError;
use std::collections::HashMap;
use std::fmt;
use std::path::Path;

/// A PDDL file is malformed or uses something unsupported.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct PddlError {
    /// File name (or label) the position refers to.
    pub file: String,
    /// 1-based line.
    pub line: u32,
    /// 1-based column.
    pub column: u32,
    /// What was expected.
    pub message: String,
}

#[derive(Debug, Clone)]
enum SExpr {
    Sym(String, u32, u32),
    List(Vec<SExpr>, u32, u32),
}

impl SExpr {
    fn pos(&self) -> (u32, u32) {
        match self {
            SExpr::Sym(_, l, c) | SExpr::List(_, l, c) => (*l, *c),
        }
    }
    fn sym(&self) -> Option<&str> {
        match self {
            SExpr::Sym(s, ..) => Some(s),
            SExpr::List(..) => None,
        }
    }
    fn list(&self) -> Option<&[SExpr]> {
        match self {
            SExpr::List(v, ..) => Some(v),
            SExpr::Sym(..) => None,
        }
    }
    fn head(&self) -> Option<&str> {
        self.list().and_then(|l| l.first()).and_then(SExpr::sym)
    }
}

impl fmt::Display for SExpr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SExpr::Sym(s, ..) => write!(f, "'{s}'"),
            SExpr::List(v, ..) => match v.first() {
                Some(SExpr::Sym(h, ..)) => write!(f, "a list '({h} ...)'"),
                _ => f.write_str("a list"),
            },
        }
    }
}

struct Reader<'a> {
    file: &'a str,
}

impl Reader<'_> {
    fn err(&self, (line, column): (u32, u32), message: impl Into<String>) -> PddlError {
        PddlError { file: self.file.to_string(), line, column, message: message.into() }
    }

    fn read(&self, src: &str) -> Result<SExpr, PddlError> {
        let mut stack: Vec<(Vec<SExpr>, u32, u32)> = Vec::new();
        let mut top: Option<SExpr> = None;
        let (mut line, mut col) = (1u32, 1u32);
        let chars: Vec<char> = src.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            match c {
                '\n' => {
                    line += 1;
                    col = 1;
                    i += 1;
                    continue;
                }
                ';' => {
                    while i < chars.len() && chars[i] != '\n' {
                        i += 1;
                    }
                    continue;
                }
                c if c.is_whitespace() => {}
                '(' => stack.push((Vec::new(), line, col)),
                ')' => {
                    let (items, l, c0) = stack.pop().ok_or_else(|| self.err((line, col), "unexpected ')'"))?;
                    let e = SExpr::List(items, l, c0);
                    match stack.last_mut() {
                        Some(parent) => parent.0.push(e),
                        None => {
                            if top.is_some() {
                                return Err(self.err((l, c0), "expected end of file after the definition, found '('"));
                            }
                            top = Some(e);
                        }
                    }
                }
                _ => {
                    let (l, c0) = (line, col);
                    let mut j = i + 1;
                    // A '?' inside a name starts a new token: `(aircraft?a)` as in zenotravel.
                    while j < chars.len() && !chars[j].is_whitespace() && !matches!(chars[j], '(' | ')' | ';' | '?') {
                        j += 1;
                    }
                    let s: String = chars[i..j].iter().collect::<String>().to_lowercase();
                    col += (j - i) as u32;
                    i = j;
                    match stack.last_mut() {
                        Some(parent) => parent.0.push(SExpr::Sym(s, l, c0)),
                        None => return Err(self.err((l, c0), format!("expected '(', found '{s}'"))),
                    }
                    continue;
                }
            }
            i += 1;
            col += 1;
        }
        if let Some((_, l, c)) = stack.last() {
            return Err(self.err((*l, *c), "expected ')' to close this '(' before end of file"));
        }
        top.ok_or_else(|| self.err((line, col), "expected '(define ...)', found end of file"))
    }
}

/// A parsed, compiled PDDL domain and problem.
#[derive(Debug, Clone)]
pub struct PddlTask {
    /// Domain name.
    pub domain_name: String,
    /// Problem name.
    pub problem_name: String,
    pub(crate) task: Task,
}

struct TypedName {
    name: String,
    ty: String,
    pos: (u32, u32),
}

struct DomainDef<'a> {
    name: String,
    types: Vec<(String, String)>,
    constants: Vec<TypedName>,
    predicates: HashMap<String, usize>,
    functions: Vec<String>,
    actions: Vec<&'a SExpr>,
}

impl PddlTask {
    /// Reads and compiles a domain and problem file.
    pub fn from_files(domain: &Path, problem: &Path) -> Result<Self, PddlError> {
        let read = |p: &Path| {
            std::fs::read_to_string(p).map_err(|e| PddlError {
                file: p.display().to_string(),
                line: 0,
                column: 0,
                message: format!("cannot read: {e}"),
            })
        };
        Self::parse(&read(domain)?, &domain.display().to_string(), &read(problem)?, &problem.display().to_string())
    }

    /// Compiles domain and problem text; `*_file` labels the positions in errors.
    pub fn parse(
        domain_src: &str,
        domain_file: &str,
        problem_src: &str,
        problem_file: &str,
    ) -> Result<Self, PddlError> {
        let dr = Reader { file: domain_file };
        let pr = Reader { file: problem_file };
        let dom = dr.read(domain_src)?;
        let prob = pr.read(problem_src)?;
        let d = parse_domain(&dr, &dom)?;
        compile(&dr, &pr, &d, &prob)
    }

    /// Number of action schemas.
    pub fn action_count(&self) -> usize {
        self.task.schemas.len()
    }

    /// Whether action costs are in use.
    pub fn uses_costs(&self) -> bool {
        self.task.use_costs
    }
}

fn expect_list<'a>(r: &Reader, e: &'a SExpr, what: &str) -> Result<&'a [SExpr], PddlError> {
    e.list().ok_or_else(|| r.err(e.pos(), format!("expected {what}, found {e}")))
}

fn expect_sym<'a>(r: &Reader, e: &'a SExpr, what: &str) -> Result<&'a str, PddlError> {
    e.sym().ok_or_else(|| r.err(e.pos(), format!("expected {what}, found {e}")))
}

fn typed_list(r: &Reader, items: &[SExpr]) -> Result<Vec<TypedName>, PddlError> {
    let mut out: Vec<TypedName> = Vec::new();
    let mut pending = 0usize;
    let mut i = 0;
    while i < items.len() {
        let s = &items[i];
        if s.sym() == Some("-") {
            let t = items.get(i + 1).ok_or_else(|| r.err(s.pos(), "expected a type after '-'"))?;
            let ty = match t {
                SExpr::Sym(name, ..) => name.clone(),
                SExpr::List(members, ..) if t.head() == Some("either") => {
                    let names =
                        members[1..].iter().map(|m| expect_sym(r, m, "a type name")).collect::<Result<Vec<_>, _>>()?;
                    format!("either:{}", names.join(":"))
                }
                _ => return Err(r.err(t.pos(), format!("expected a type name after '-', found {t}"))),
            };
            let n = out.len();
            for tn in &mut out[n - pending..] {
                tn.ty = ty.clone();
            }
            pending = 0;
            i += 2;
            continue;
        }
        let name = expect_sym(r, s, "a name")?;
        out.push(TypedName { name: name.to_string(), ty: "object".into(), pos: s.pos() });
        pending += 1;
        i += 1;
    }
    Ok(out)
}

fn parse_domain<'a>(r: &Reader, e: &'a SExpr) -> Result<DomainDef<'a>, PddlError> {
    let items = expect_list(r, e, "'(define (domain ...) ...)'")?;
    if items.first().and_then(SExpr::sym) != Some("define") {
        return Err(r.err(e.pos(), "expected '(define (domain NAME) ...)'"));
    }
    let header = items.get(1).ok_or_else(|| r.err(e.pos(), "expected '(domain NAME)' after 'define'"))?;
    let h = expect_list(r, header, "'(domain NAME)'")?;
    if h.first().and_then(SExpr::sym) != Some("domain") || h.len() != 2 {
        return Err(r.err(header.pos(), "expected '(domain NAME)' (is this a problem file?)"));
    }
    let mut d = DomainDef {
        name: expect_sym(r, &h[1], "a domain name")?.to_string(),
        types: vec![],
        constants: vec![],
        predicates: HashMap::new(),
        functions: vec![],
        actions: vec![],
    };
    for sec in &items[2..] {
        let l = expect_list(r, sec, "a domain section")?;
        match sec.head() {
            Some(":requirements") => {
                for req in &l[1..] {
                    if matches!(req.sym(), Some(":durative-actions" | ":fluents" | ":numeric-fluents" | ":derived-predicates")) {
                        return Err(r.err(req.pos(), format!("requirement {} is not supported", req.sym().unwrap_or(""))));
                    }
                }
            }
            Some(":types") => {
                d.types = typed_list(r, &l[1..])?.into_iter().map(|t| (t.name, t.ty)).collect();
            }
            Some(":constants") => d.constants = typed_list(r, &l[1..])?,
            Some(":predicates") => {
                for p in &l[1..] {
                    let pl = expect_list(r, p, "a predicate declaration '(name ?x ...)'")?;
                    let name = expect_sym(r, pl.first().unwrap_or(p), "a predicate name")?;
                    let params = typed_list(r, &pl[1..])?;
                    d.predicates.insert(name.to_string(), params.len());
                }
            }
            Some(":functions") => {
                for f in &l[1..] {
                    if let Some(n) = f.list().and_then(|fl| fl.first()).and_then(SExpr::sym) {
                        d.functions.push(n.to_string());
                    }
                }
            }
            Some(":action") => d.actions.push(sec),
            Some(":derived") => return Err(r.err(sec.pos(), "':derived' predicates are not supported")),
            Some(":durative-action") => return Err(r.err(sec.pos(), "durative actions are not supported")),
            _ => return Err(r.err(sec.pos(), format!("expected a domain section (:requirements, :types, :constants, :predicates, :functions, :action), found {sec}"))),
        }
    }
    Ok(d)
}

struct Cx<'a> {
    r: &'a Reader<'a>,
    task: Task,
    type_ids: HashMap<String, TypeId>,
    arity: HashMap<String, usize>,
    functions: Vec<String>,
}

struct Vars {
    names: Vec<(String, u32)>,
    next: u32,
}

impl Cx<'_> {
    /// A declared type, or the union type of an `(either a b)`.
    fn type_id(&mut self, name: &str) -> Option<TypeId> {
        if let Some(&t) = self.type_ids.get(name) {
            return Some(t);
        }
        let parts = name.strip_prefix("either:")?;
        let mut members = std::collections::BTreeSet::new();
        for p in parts.split(':') {
            let t = *self.type_ids.get(p)?;
            members.extend(self.task.type_objects(t).iter().copied());
        }
        let id = self.task.add_type(name, members.into_iter().collect());
        self.type_ids.insert(name.to_string(), id);
        Some(id)
    }

    fn term(&mut self, e: &SExpr, vars: &Vars) -> Result<LTerm, PddlError> {
        let s = expect_sym(self.r, e, "a variable or constant")?;
        if s.starts_with('?') {
            vars.names
                .iter()
                .rev()
                .find(|(n, _)| n == s)
                .map(|(_, slot)| LTerm::Var(*slot))
                .ok_or_else(|| self.r.err(e.pos(), format!("unknown variable '{s}'")))
        } else {
            self.task.object_index.get(s).map(|&o| LTerm::Obj(o)).ok_or_else(|| {
                self.r.err(e.pos(), format!("unknown constant '{s}' (declare it in :constants or :objects)"))
            })
        }
    }

    fn atom(&mut self, l: &[SExpr], at: &SExpr, vars: &Vars) -> Result<LAtom, PddlError> {
        let name = expect_sym(self.r, &l[0], "a predicate name")?;
        let Some(&n) = self.arity.get(name) else {
            return Err(self.r.err(l[0].pos(), format!("unknown predicate '{name}'")));
        };
        if n != l.len() - 1 {
            return Err(self.r.err(at.pos(), format!("predicate '{name}' takes {n} arguments, found {}", l.len() - 1)));
        }
        let args = l[1..].iter().map(|a| self.term(a, vars)).collect::<Result<Vec<_>, _>>()?;
        let pred = self.task.pred(name, name, n, PredKind::Plain);
        Ok(LAtom { pred, args })
    }

    fn bind(&mut self, e: &SExpr, vars: &mut Vars) -> Result<Vec<(u32, TypeId)>, PddlError> {
        let l = expect_list(self.r, e, "a variable list '(?x - type ...)'")?;
        let mut out = Vec::new();
        for tn in typed_list(self.r, l)? {
            if !tn.name.starts_with('?') {
                return Err(self.r.err(tn.pos, format!("expected a variable '?name', found '{}'", tn.name)));
            }
            let t = self.type_id(&tn.ty).ok_or_else(|| self.r.err(tn.pos, format!("unknown type '{}'", tn.ty)))?;
            let slot = vars.next;
            vars.next += 1;
            vars.names.push((tn.name, slot));
            out.push((slot, t));
        }
        Ok(out)
    }

    fn cond(&mut self, e: &SExpr, pol: bool, vars: &mut Vars) -> Result<Cond, PddlError> {
        let l = expect_list(self.r, e, "a condition '(...)'")?;
        if l.is_empty() {
            return Ok(if pol { Cond::True } else { Cond::False });
        }
        let head = expect_sym(self.r, &l[0], "a predicate or connective")?;
        Ok(match head {
            "and" | "or" => {
                let items = l[1..].iter().map(|i| self.cond(i, pol, vars)).collect::<Result<Vec<_>, _>>()?;
                if (head == "and") == pol { Cond::And(items) } else { Cond::Or(items) }
            }
            "not" => {
                let inner = l.get(1).ok_or_else(|| self.r.err(e.pos(), "expected a condition after 'not'"))?;
                self.cond(inner, !pol, vars)?
            }
            "imply" => {
                if l.len() != 3 {
                    return Err(self.r.err(e.pos(), "expected '(imply A B)'"));
                }
                let a = self.cond(&l[1], !pol, vars)?;
                let b = self.cond(&l[2], pol, vars)?;
                if pol { Cond::Or(vec![a, b]) } else { Cond::And(vec![a, b]) }
            }
            "exists" | "forall" => {
                if l.len() != 3 {
                    return Err(self.r.err(e.pos(), format!("expected '({head} (?x - type) CONDITION)'")));
                }
                let n = vars.names.len();
                let slots = self.bind(&l[1], vars)?;
                let body = self.cond(&l[2], pol, vars);
                vars.names.truncate(n);
                let body = Box::new(body?);
                if (head == "exists") == pol { Cond::Exists(slots, body) } else { Cond::Forall(slots, body) }
            }
            "=" => {
                if l.len() != 3 {
                    return Err(self.r.err(e.pos(), "expected '(= a b)'"));
                }
                Cond::Eq(self.term(&l[1], vars)?, self.term(&l[2], vars)?, pol)
            }
            _ => Cond::Lit(self.atom(l, e, vars)?, pol),
        })
    }

    fn effect(&mut self, e: &SExpr, vars: &mut Vars, out: &mut Vec<LEff>) -> Result<(), PddlError> {
        let l = expect_list(self.r, e, "an effect '(...)'")?;
        if l.is_empty() {
            return Ok(());
        }
        let head = expect_sym(self.r, &l[0], "a predicate or effect keyword")?;
        match head {
            "and" => {
                for i in &l[1..] {
                    self.effect(i, vars, out)?;
                }
            }
            "not" => {
                let inner = l.get(1).ok_or_else(|| self.r.err(e.pos(), "expected an atom after 'not'"))?;
                let il = expect_list(self.r, inner, "an atom '(p ...)'")?;
                out.push(LEff::Del(self.atom(il, inner, vars)?));
            }
            "forall" => {
                if l.len() != 3 {
                    return Err(self.r.err(e.pos(), "expected '(forall (?x - type) EFFECT)'"));
                }
                let n = vars.names.len();
                let slots = self.bind(&l[1], vars)?;
                let mut inner = Vec::new();
                let r = self.effect(&l[2], vars, &mut inner);
                vars.names.truncate(n);
                r?;
                out.push(LEff::Forall(slots, inner));
            }
            "when" => {
                if l.len() != 3 {
                    return Err(self.r.err(e.pos(), "expected '(when CONDITION EFFECT)'"));
                }
                let c = self.cond(&l[1], true, vars)?;
                let mut inner = Vec::new();
                self.effect(&l[2], vars, &mut inner)?;
                out.push(LEff::When(c, inner));
            }
            "increase" => {
                let target = l.get(1).and_then(SExpr::head);
                if target != Some("total-cost") || l.len() != 3 {
                    return Err(self
                        .r
                        .err(e.pos(), "only '(increase (total-cost) AMOUNT)' is supported among numeric effects"));
                }
                let amount = &l[2];
                let c = match amount {
                    SExpr::Sym(s, ..) => CostExpr::Const(
                        s.parse::<f64>()
                            .map_err(|_| self.r.err(amount.pos(), format!("expected a number, found '{s}'")))?
                            as i64,
                    ),
                    SExpr::List(fl, ..) => {
                        let name = expect_sym(self.r, &fl[0], "a function name")?.to_string();
                        if !self.functions.contains(&name) {
                            return Err(self.r.err(amount.pos(), format!("unknown function '{name}'")));
                        }
                        let args = fl[1..].iter().map(|a| self.term(a, vars)).collect::<Result<Vec<_>, _>>()?;
                        CostExpr::Fluent(name, args)
                    }
                };
                out.push(LEff::Cost(c));
            }
            "decrease" | "assign" | "scale-up" | "scale-down" => {
                return Err(self.r.err(e.pos(), format!("numeric effect '{head}' is not supported")));
            }
            _ => out.push(LEff::Add(self.atom(l, e, vars)?)),
        }
        Ok(())
    }
}

/// The sections of a problem file.
struct ProblemDef<'a> {
    name: String,
    objects: Vec<TypedName>,
    init: Option<&'a SExpr>,
    goal: &'a SExpr,
    metric: bool,
}

/// Reads the problem header and sections (checking they are for domain `d`).
fn parse_problem<'a>(pr: &Reader, d: &DomainDef, prob: &'a SExpr) -> Result<ProblemDef<'a>, PddlError> {
    let items = expect_list(pr, prob, "'(define (problem ...) ...)'")?;
    if items.first().and_then(SExpr::sym) != Some("define") {
        return Err(pr.err(prob.pos(), "expected '(define (problem NAME) ...)'"));
    }
    let header = items.get(1).ok_or_else(|| pr.err(prob.pos(), "expected '(problem NAME)'"))?;
    let h = expect_list(pr, header, "'(problem NAME)'")?;
    if h.first().and_then(SExpr::sym) != Some("problem") || h.len() != 2 {
        return Err(pr.err(header.pos(), "expected '(problem NAME)' (is this a domain file?)"));
    }
    let name = expect_sym(pr, &h[1], "a problem name")?.to_string();
    let mut objects: Vec<TypedName> = Vec::new();
    let mut init: Option<&SExpr> = None;
    let mut goal: Option<&SExpr> = None;
    let mut metric = false;
    for sec in &items[2..] {
        let l = expect_list(pr, sec, "a problem section")?;
        match sec.head() {
            Some(":domain") => {
                let name = l.get(1).and_then(SExpr::sym).unwrap_or("");
                if name != d.name {
                    return Err(pr.err(
                        sec.pos(),
                        format!("problem is for domain '{name}', but the domain file defines '{}'", d.name),
                    ));
                }
            }
            Some(":objects") => objects = typed_list(pr, &l[1..])?,
            Some(":init") => init = Some(sec),
            Some(":goal") => goal = Some(sec),
            Some(":metric") => {
                let ok = l.get(1).and_then(SExpr::sym) == Some("minimize")
                    && l.get(2).and_then(SExpr::head) == Some("total-cost");
                if !ok {
                    return Err(pr.err(sec.pos(), "only '(:metric minimize (total-cost))' is supported"));
                }
                metric = true;
            }
            Some(":requirements") => {}
            _ => {
                return Err(pr.err(
                    sec.pos(),
                    format!("expected a problem section (:domain, :objects, :init, :goal, :metric), found {sec}"),
                ));
            }
        }
    }
    let goal = goal.ok_or_else(|| pr.err(prob.pos(), "expected a ':goal' section"))?;
    Ok(ProblemDef { name, objects, init, goal, metric })
}

/// A task with the objects (domain constants, then problem objects) and one
/// type per declared type, holding the objects of it and its subtypes.
fn types_and_objects(
    dr: &Reader,
    pr: &Reader,
    d: &DomainDef,
    objects: &[TypedName],
) -> Result<(Task, HashMap<String, TypeId>), PddlError> {
    let mut task = Task::new(Dialect::Pddl);
    // Parents, then objects of each type including subtypes.
    let mut parent: HashMap<String, String> = HashMap::new();
    parent.insert("object".into(), String::new());
    for (t, p) in &d.types {
        if t != "object" {
            parent.insert(t.clone(), p.clone());
            parent.entry(p.clone()).or_insert_with(|| "object".into());
        }
    }
    let all: Vec<&TypedName> = d.constants.iter().chain(objects.iter()).collect();
    for o in &all {
        if !parent.contains_key(&o.ty) {
            let file = if d.constants.iter().any(|c| std::ptr::eq(c, *o)) { dr } else { pr };
            return Err(file.err(o.pos, format!("unknown type '{}'", o.ty)));
        }
        task.object(&o.name);
    }
    let mut type_names: Vec<String> = parent.keys().cloned().collect();
    type_names.sort();
    let mut type_ids = HashMap::new();
    for t in &type_names {
        let members: Vec<ObjId> = all
            .iter()
            .filter(|o| {
                let mut cur = o.ty.as_str();
                let mut guard = 0;
                loop {
                    if cur == t {
                        return true;
                    }
                    guard += 1;
                    match parent.get(cur) {
                        Some(p) if !p.is_empty() && guard < 64 => cur = p,
                        _ => return t == "object",
                    }
                }
            })
            .map(|o| task.object_index[&o.name])
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        let id = task.add_type(t, members);
        type_ids.insert(t.clone(), id);
    }
    Ok((task, type_ids))
}

fn compile(dr: &Reader, pr: &Reader, d: &DomainDef, prob: &SExpr) -> Result<PddlTask, PddlError> {
    let problem = parse_problem(pr, d, prob)?;
    let (task, type_ids) = types_and_objects(dr, pr, d, &problem.objects)?;
    let mut cx = Cx { r: dr, task, type_ids, arity: d.predicates.clone(), functions: d.functions.clone() };
    for a in &d.actions {
        cx.action(a)?;
    }
    // Problem parts: errors point into the problem file.
    cx.r = pr;
    if let Some(init) = problem.init {
        for fact in &init.list().unwrap_or(&[])[1..] {
            cx.init_fact(fact)?;
        }
    }
    let goal = problem.goal;
    let gl = expect_list(pr, goal, "'(:goal CONDITION)'")?;
    let gexpr = gl.get(1).ok_or_else(|| pr.err(goal.pos(), "expected a condition in ':goal'"))?;
    let mut vars = Vars { names: vec![], next: 0 };
    cx.task.goal = cx.cond(gexpr, true, &mut vars)?;
    cx.task.goal_vars = vars.next as usize;
    cx.task.use_costs = problem.metric;
    Ok(PddlTask { domain_name: d.name.clone(), problem_name: problem.name, task: cx.task })
}

impl Cx<'_> {
    /// Compiles one `(:action ...)` into a schema of the task.
    fn action(&mut self, a: &SExpr) -> Result<(), PddlError> {
        let dr = self.r;
        let l = a.list().unwrap_or(&[]);
        let name = expect_sym(dr, l.get(1).unwrap_or(a), "an action name")?.to_string();
        let mut vars = Vars { names: vec![], next: 0 };
        let mut params = Vec::new();
        let mut pre = Cond::True;
        let mut eff = Vec::new();
        let mut i = 2;
        while i < l.len() {
            let key = expect_sym(dr, &l[i], "':parameters', ':precondition' or ':effect'")?;
            let val = l.get(i + 1).ok_or_else(|| dr.err(l[i].pos(), format!("expected a value after '{key}'")))?;
            match key {
                ":parameters" => {
                    let slots = self.bind(val, &mut vars)?;
                    params = slots.iter().map(|&(s, t)| (vars.names[s as usize].0.clone(), t)).collect();
                }
                ":precondition" => pre = self.cond(val, true, &mut vars)?,
                ":effect" => self.effect(val, &mut vars, &mut eff)?,
                _ => {
                    return Err(dr.err(
                        l[i].pos(),
                        format!("expected ':parameters', ':precondition' or ':effect', found '{key}'"),
                    ));
                }
            }
            i += 2;
        }
        let mut var_names: Vec<String> = params.iter().map(|(n, _)| n.clone()).collect();
        while var_names.len() < vars.next as usize {
            var_names.push(format!("?q{}", var_names.len()));
        }
        self.task.schemas.push(Schema { name, params, var_names, pre, eff });
        Ok(())
    }

    /// Adds one initial fact: an atom, a `(= (f args) N)` function value, or
    /// a `(not ...)` (closed world: nothing to add).
    fn init_fact(&mut self, fact: &SExpr) -> Result<(), PddlError> {
        let pr = self.r;
        let fl = expect_list(pr, fact, "an initial fact '(p ...)'")?;
        match fact.head() {
            Some("=") => {
                let (Some(lhs), Some(rhs)) = (fl.get(1), fl.get(2)) else {
                    return Err(pr.err(fact.pos(), "expected '(= (f args) NUMBER)'"));
                };
                let ll = expect_list(pr, lhs, "a function term '(f args)'")?;
                let fname = expect_sym(pr, &ll[0], "a function name")?.to_string();
                let mut args = Vec::new();
                for a in &ll[1..] {
                    let s = expect_sym(pr, a, "an object")?;
                    args.push(
                        *self
                            .task
                            .object_index
                            .get(s)
                            .ok_or_else(|| pr.err(a.pos(), format!("unknown object '{s}'")))?,
                    );
                }
                let v = expect_sym(pr, rhs, "a number")?;
                let v: f64 = v.parse().map_err(|_| pr.err(rhs.pos(), format!("expected a number, found '{v}'")))?;
                self.task.numeric.insert((fname, args), v as i64);
            }
            Some("not") => {}
            _ => {
                let vars = Vars { names: vec![], next: 0 };
                let a = self.atom(fl, fact, &vars)?;
                let args = a
                    .args
                    .iter()
                    .map(|t| match t {
                        LTerm::Obj(o) => *o,
                        LTerm::Var(_) => 0,
                    })
                    .collect();
                self.task.init.push(GAtom { pred: a.pred, args });
            }
        }
        Ok(())
    }
}

/// Plans a PDDL task.
pub fn plan(task: &PddlTask, config: &SearchConfig) -> Result<PlanOutcome, GroundError> {
    plan_task(&task.task, config)
}

/// Replays a linear plan; returns its cost (unit cost without a metric) or the
/// first failing step (index, action, literal) or the unmet goal.
pub fn validate(task: &PddlTask, steps: &[PlanStep]) -> Result<i64, ValidationError> {
    let steps: Vec<PlanStep> = steps
        .iter()
        .map(|s| PlanStep { action: s.action.to_lowercase(), args: s.args.iter().map(|a| a.to_lowercase()).collect() })
        .collect();
    Ok(crate::validate::validate(&task.task, &Plan::linear(steps))?.cost)
}
