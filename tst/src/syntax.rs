//! The TST text syntax (thesis section 3.2), parsed with located errors and printed back.
//!
//! ```text
//! tst    := NAME [ '(' VAR {',' VAR} ')' ] '=' [ 'with' VAR {',' VAR} ] task { where }
//! task   := 'sequence' list | 'concurrent' list
//!         | 'while' COND body | 'if' COND 'then' tst 'else' body
//!         | 'goal' ACTION | ACTION
//! list   := tst {';' tst} | '{' tst {';' tst} '}'
//! body   := tst | '{' tst '}'
//! ACTION := NAME {'-' NAME} '(' [ arg {',' arg} ] ')'      e.g. scan(TS2, TE2, Speed2, AreaA)
//! arg    := VAR | NUMBER | '-' NUMBER | STRING
//! where  := 'where' rel {'and' rel}
//! rel    := expr ('<=' | '<' | '=' | '!=' | '>=' | '>') expr
//! expr   := term {('+' | '-') term};  term := factor {('*' | '/') factor}
//! factor := NUMBER | VAR | NAME '(' [expr {',' expr}] ')' | '(' expr ')' | '-' factor
//! VAR    := NAME {'.' NAME};  NAME := [A-Za-z_][A-Za-z0-9_]*
//! COND   := a FIPA ACL query-if message in string form, e.g.
//!           (query-if :receiver (set (agent-identifier :name uav1)) :content "((battery-ok))")
//! ```
//!
//! Comments run from `#` or `//` to the end of the line. The first two node parameters are
//! the start and end times (a node with fewer gets implicit `NAME.TS`, `NAME.TE`); every
//! node also has the platform variable `NAME.P`.
//!
//! **Where a `where` belongs.** The thesis writes `... tau3 = scan(...) where cons_tau1;`
//! for a constraint of `tau1`, the composite whose last child `tau3` is. rade resolves
//! this as the thesis's semantics asks, by scope: a `where` clause belongs to the innermost
//! node, among the node just parsed and the composites it closes, whose own scope
//! (parameters, `with` variables, implicit `.TS`, `.TE`, `.P`) contains every undotted name
//! the clause uses; dotted names (`tau2.TS`) may be used anywhere. Consecutive clauses
//! attach in order, never further in than the previous one. `{ ... }` around a list ends it
//! explicitly; the printer writes braces only where a clause would otherwise attach to a
//! different node.
//!
//! **Platforms.** In a node's own clause, `NAME.P = uav1` (a bare name in no scope) assigns
//! the platform in advance, and `NAME.P = OTHER.P` puts the two nodes in one compound task
//! (they must share a platform); these fill [`Node::platform`] and [`Node::compound`].

use std::fmt::Write as _;

use rade_constraints::expr::{Expr, Op, Relation};
use rade_constraints::Cmp;

use crate::model::{Arg, Node, Task};

/// A syntax error: where (1-based line and column) and what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{line}:{column}: expected {expected}, found {found}")]
pub struct SyntaxError {
    pub line: usize,
    pub column: usize,
    pub expected: String,
    pub found: String,
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Name(String),
    Num(i64),
    Str(String),
    Sym(&'static str),
    Eof,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Name(n) => format!("`{n}`"),
            Tok::Num(n) => format!("`{n}`"),
            Tok::Str(s) => format!("{s:?}"),
            Tok::Sym(s) => format!("`{s}`"),
            Tok::Eof => "end of input".into(),
        }
    }
}

const SYMS: [&str; 16] = [
    "<=", ">=", "!=", "(", ")", ",", ";", "=", "<", ">", "+", "-", "*", "/", "{", "}",
];
const KEYWORDS: [&str; 10] = [
    "with",
    "where",
    "and",
    "sequence",
    "concurrent",
    "while",
    "if",
    "then",
    "else",
    "goal",
];

/// How deep an expression's tree may be: parentheses, negations, calls, and each operator
/// of a chain such as `1 + 1 + ... + 1` (which builds one level per operator without the
/// parser recursing). The parser and everything that later walks an expression recurse
/// once per level, so without a limit a peer's text could overflow the stack and abort the
/// process, which no panic containment catches.
pub const MAX_DEPTH: usize = 128;

/// How deeply nodes may nest (a node inside a sequence inside a concurrent ...). Lower than
/// [`MAX_DEPTH`] because a node level costs far more stack (about 5 KiB in a release build
/// and 40 KiB in a debug build, where every temporary `Node` keeps its own slot): 32
/// levels fit a 2 MiB thread stack (actix's and the test harness's) in either build. The
/// thesis's TSTs nest four or five levels.
pub const MAX_NODE_DEPTH: usize = 32;

/// A `where` clause that fits none of the nodes it closes, with its offset, handed up to an
/// enclosing node.
type Pending = Option<(Vec<Relation>, usize)>;

struct Parser<'a> {
    src: &'a str,
    pos: usize,
    /// The next token, its start and end offsets.
    peeked: Option<(Tok, usize, usize)>,
    /// Nodes open around the current position.
    nodes: usize,
    /// Expression levels open around the current position (parentheses, negations, calls).
    nesting: usize,
}

impl<'a> Parser<'a> {
    fn new(src: &'a str) -> Self {
        Parser {
            src,
            pos: 0,
            peeked: None,
            nodes: 0,
            nesting: 0,
        }
    }

    fn too_deep(&mut self, what: &str) -> SyntaxError {
        self.too_deep_by(MAX_DEPTH, what)
    }

    fn too_deep_nodes(&mut self) -> SyntaxError {
        self.too_deep_by(MAX_NODE_DEPTH, "nested nodes")
    }

    fn too_deep_by(&mut self, limit: usize, what: &str) -> SyntaxError {
        let start = self.peek().map(|t| t.1).unwrap_or(self.pos);
        self.error_at(
            start,
            &format!("at most {limit} levels of {what}"),
            "one level more".into(),
        )
    }

    /// `e` with one more level, or an error once its tree would be deeper than
    /// [`MAX_DEPTH`].
    fn deeper(&mut self, e: Expr, depth: usize) -> Result<(Expr, usize), SyntaxError> {
        if depth > MAX_DEPTH {
            return Err(self.too_deep("expression nesting"));
        }
        Ok((e, depth))
    }
}

/// Parses one TST.
pub fn parse(src: &str) -> Result<Node, SyntaxError> {
    let mut p = Parser::new(src);
    let (mut node, pending) = p.tst()?;
    if let Some((rels, at)) = pending {
        return Err(p.error_at(
            at,
            "a `where` clause using only names in the scope of an enclosing node",
            describe_names(&rels),
        ));
    }
    let (t, start, _) = p.peek()?;
    if t != Tok::Eof {
        return Err(p.error_at(
            start,
            "end of input (a `;` separates siblings only inside a sequence or concurrent)",
            t.describe(),
        ));
    }
    let mut names: Vec<String> = node.walk().iter().map(|n| n.name.clone()).collect();
    names.sort();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(p.error_at(0, "unique node names", format!("`{}` twice", w[0])));
    }
    resolve_platforms(&mut node);
    Ok(node)
}

fn describe_names(rels: &[Relation]) -> String {
    let mut names = Vec::new();
    for r in rels {
        r.lhs.names(&mut names);
        r.rhs.names(&mut names);
    }
    names.sort();
    names.dedup();
    format!("a clause naming {}", names.join(", "))
}

impl<'a> Parser<'a> {
    fn line_col(&self, offset: usize) -> (usize, usize) {
        // An offset from the embedded ACL parser may fall inside a character: step back.
        let mut end = offset.min(self.src.len());
        while !self.src.is_char_boundary(end) {
            end -= 1;
        }
        let before = &self.src[..end];
        let line = before.matches('\n').count() + 1;
        let column = before
            .rsplit('\n')
            .next()
            .map(|l| l.chars().count())
            .unwrap_or(0)
            + 1;
        (line, column)
    }

    fn error_at(&self, offset: usize, expected: &str, found: String) -> SyntaxError {
        let (line, column) = self.line_col(offset);
        SyntaxError {
            line,
            column,
            expected: expected.into(),
            found,
        }
    }

    fn skip_space(&mut self) {
        loop {
            let rest = &self.src[self.pos..];
            let trimmed = rest.trim_start();
            self.pos += rest.len() - trimmed.len();
            if trimmed.starts_with('#') || trimmed.starts_with("//") {
                self.pos += trimmed.find('\n').unwrap_or(trimmed.len());
            } else {
                return;
            }
        }
    }

    fn lex(&mut self) -> Result<(Tok, usize, usize), SyntaxError> {
        self.skip_space();
        let start = self.pos;
        let rest = &self.src[start..];
        let Some(c) = rest.chars().next() else {
            return Ok((Tok::Eof, start, start));
        };
        if c.is_ascii_alphabetic() || c == '_' {
            let mut end = start;
            for (i, ch) in rest.char_indices() {
                let ok = ch.is_ascii_alphanumeric()
                    || ch == '_'
                    || (ch == '.'
                        && rest[i + 1..]
                            .starts_with(|n: char| n.is_ascii_alphabetic() || n == '_'));
                if !ok {
                    break;
                }
                end = start + i + ch.len_utf8();
            }
            return Ok((Tok::Name(self.src[start..end].to_string()), start, end));
        }
        if c.is_ascii_digit() {
            let len = rest
                .find(|ch: char| !ch.is_ascii_digit())
                .unwrap_or(rest.len());
            let text = &rest[..len];
            let n = text.parse::<i64>().map_err(|_| {
                self.error_at(start, "a number that fits in 64 bits", format!("`{text}`"))
            })?;
            return Ok((Tok::Num(n), start, start + len));
        }
        if c == '"' {
            let mut out = String::new();
            let mut chars = rest.char_indices().skip(1);
            while let Some((i, ch)) = chars.next() {
                match ch {
                    '"' => return Ok((Tok::Str(out), start, start + i + 1)),
                    '\\' => match chars.next() {
                        Some((_, e)) => out.push(e),
                        None => break,
                    },
                    _ => out.push(ch),
                }
            }
            return Err(self.error_at(
                self.src.len(),
                &format!(
                    "`\"` closing the string opened at {}:{}",
                    self.line_col(start).0,
                    self.line_col(start).1
                ),
                "end of input".into(),
            ));
        }
        for s in SYMS {
            if rest.starts_with(s) {
                return Ok((Tok::Sym(s), start, start + s.len()));
            }
        }
        Err(self.error_at(
            start,
            "a name, number, string or one of ( ) , ; = < <= > >= != + - * / { }",
            format!("`{c}`"),
        ))
    }

    fn peek(&mut self) -> Result<(Tok, usize, usize), SyntaxError> {
        if self.peeked.is_none() {
            let t = self.lex()?;
            self.peeked = Some(t);
        }
        Ok(self
            .peeked
            .clone()
            .unwrap_or((Tok::Eof, self.pos, self.pos)))
    }

    fn next(&mut self) -> Result<(Tok, usize, usize), SyntaxError> {
        let t = self.peek()?;
        self.peeked = None;
        self.pos = t.2;
        Ok(t)
    }

    fn is_sym(&mut self, s: &str) -> Result<bool, SyntaxError> {
        Ok(matches!(self.peek()?.0, Tok::Sym(x) if x == s))
    }

    fn is_kw(&mut self, k: &str) -> Result<bool, SyntaxError> {
        Ok(matches!(&self.peek()?.0, Tok::Name(x) if x == k))
    }

    fn expect_sym(&mut self, s: &str, what: &str) -> Result<usize, SyntaxError> {
        let (t, start, _) = self.peek()?;
        if matches!(t, Tok::Sym(x) if x == s) {
            self.next()?;
            Ok(start)
        } else {
            Err(self.error_at(start, what, t.describe()))
        }
    }

    fn expect_kw(&mut self, k: &str) -> Result<(), SyntaxError> {
        let (t, start, _) = self.peek()?;
        if matches!(&t, Tok::Name(x) if x == k) {
            self.next()?;
            Ok(())
        } else {
            Err(self.error_at(start, &format!("`{k}`"), t.describe()))
        }
    }

    /// A name that is not a keyword.
    fn name(&mut self, what: &str) -> Result<String, SyntaxError> {
        let (t, start, _) = self.peek()?;
        match t {
            Tok::Name(n) if !KEYWORDS.contains(&n.as_str()) => {
                self.next()?;
                Ok(n)
            }
            other => Err(self.error_at(start, what, other.describe())),
        }
    }

    fn vars(&mut self) -> Result<Vec<String>, SyntaxError> {
        let mut v = vec![self.name("a variable name")?];
        while self.is_sym(",")? {
            self.next()?;
            v.push(self.name("a variable name after `,`")?);
        }
        Ok(v)
    }

    /// A TST and, if a `where` clause after it fits none of the nodes it closes, that
    /// clause (with its offset) for an enclosing node to take.
    fn tst(&mut self) -> Result<(Node, Pending), SyntaxError> {
        if self.nodes >= MAX_NODE_DEPTH {
            return Err(self.too_deep_nodes());
        }
        self.nodes += 1;
        let node = self.tst_inner();
        self.nodes -= 1;
        node
    }

    fn tst_inner(&mut self) -> Result<(Node, Pending), SyntaxError> {
        let name = self.name("a node name")?;
        let mut params = Vec::new();
        if self.is_sym("(")? {
            self.next()?;
            params = self.vars()?;
            self.expect_sym(")", "`,` or `)` closing the node parameters")?;
        }
        self.expect_sym("=", "`=` after the node interface")?;
        let mut with = Vec::new();
        if self.is_kw("with")? {
            self.next()?;
            with = self.vars()?;
        }
        let (task, mut pending) = self.task()?;
        let mut node = Node::new(name, task);
        node.params = params;
        node.with = with;
        // A clause handed up by the last child, then clauses that follow.
        loop {
            let (rels, at) = match pending.take() {
                Some(p) => p,
                None => {
                    if !self.is_kw("where")? {
                        return Ok((node, None));
                    }
                    let at = self.next()?.1;
                    (self.constraints()?, at)
                }
            };
            if fits(&node, &rels) {
                node.constraints.extend(rels);
            } else {
                return Ok((node, Some((rels, at))));
            }
        }
    }

    fn task(&mut self) -> Result<(Task, Pending), SyntaxError> {
        let (t, start, _) = self.peek()?;
        let Tok::Name(word) = t.clone() else {
            return Err(self.error_at(
                start,
                "a task: sequence, concurrent, while, if, goal or an action name(args)",
                t.describe(),
            ));
        };
        match word.as_str() {
            "sequence" | "concurrent" => {
                self.next()?;
                let braced = self.is_sym("{")?;
                if braced {
                    self.next()?;
                }
                let mut children = Vec::new();
                let mut pending;
                loop {
                    let (child, p) = self.tst()?;
                    children.push(child);
                    pending = p;
                    if pending.is_none() && self.is_sym(";")? {
                        self.next()?;
                        continue;
                    }
                    break;
                }
                if braced {
                    if let Some((rels, at)) = pending {
                        return Err(self.error_at(
                            at,
                            "a `where` clause that fits the node it follows (inside braces)",
                            describe_names(&rels),
                        ));
                    }
                    self.expect_sym("}", "`;` or `}` closing the list")?;
                }
                let task = if word == "sequence" {
                    Task::Sequence(children)
                } else {
                    Task::Concurrent(children)
                };
                Ok((task, pending))
            }
            "while" => {
                self.next()?;
                let condition = self.condition()?;
                let (body, pending) = self.body()?;
                Ok((
                    Task::Loop {
                        condition,
                        body: Box::new(body),
                    },
                    pending,
                ))
            }
            "if" => {
                self.next()?;
                let condition = self.condition()?;
                self.expect_kw("then")?;
                let (then, p) = self.tst()?;
                if let Some((rels, at)) = p {
                    return Err(self.error_at(at, "a `where` clause that fits the `then` branch (write the `if` node's own clause after the `else` branch)", describe_names(&rels)));
                }
                self.expect_kw("else")?;
                let (otherwise, pending) = self.body()?;
                Ok((
                    Task::Select {
                        condition,
                        then: Box::new(then),
                        otherwise: Box::new(otherwise),
                    },
                    pending,
                ))
            }
            "goal" => {
                self.next()?;
                let (name, args) = self.action()?;
                Ok((Task::Goal { name, args }, None))
            }
            _ if KEYWORDS.contains(&word.as_str()) => Err(self.error_at(
                start,
                "a task: sequence, concurrent, while, if, goal or an action name(args)",
                t.describe(),
            )),
            _ => {
                let (name, args) = self.action()?;
                Ok((Task::Action { name, args }, None))
            }
        }
    }

    /// A loop body or else branch, optionally in braces that close it.
    fn body(&mut self) -> Result<(Node, Pending), SyntaxError> {
        if !self.is_sym("{")? {
            return self.tst();
        }
        self.next()?;
        let (n, pending) = self.tst()?;
        if let Some((rels, at)) = pending {
            return Err(self.error_at(
                at,
                "a `where` clause that fits the node it follows (inside braces)",
                describe_names(&rels),
            ));
        }
        self.expect_sym("}", "`}` closing the braced TST")?;
        Ok((n, None))
    }

    fn condition(&mut self) -> Result<rade_acl::AclMessage, SyntaxError> {
        self.peeked = None;
        self.skip_space();
        let start = self.pos;
        let (m, len) = rade_acl::codec::parse_message_prefix(&self.src[start..]).map_err(|e| {
            self.error_at(
                start + e.offset,
                &format!("a FIPA ACL query-if message: {}", e.expected),
                e.found.clone(),
            )
        })?;
        if m.performative != rade_acl::Performative::QueryIf {
            return Err(self.error_at(
                start,
                "a query-if message as the condition",
                format!("a {} message", m.performative),
            ));
        }
        self.pos = start + len;
        Ok(m)
    }

    fn action(&mut self) -> Result<(String, Vec<Arg>), SyntaxError> {
        let mut name = self.name("an action name")?;
        // Hyphenated names (load-box) are written without spaces around the hyphens.
        loop {
            let end_of_name = self.pos;
            let (t, start, _) = self.peek()?;
            if t == Tok::Sym("-") && start == end_of_name {
                let save = (self.pos, self.peeked.clone());
                self.next()?;
                let end_of_hyphen = self.pos;
                let (t2, s2, _) = self.peek()?;
                if let (Tok::Name(n), true) = (&t2, s2 == end_of_hyphen) {
                    name.push('-');
                    name.push_str(n);
                    self.next()?;
                    continue;
                }
                self.pos = save.0;
                self.peeked = save.1;
            }
            break;
        }
        self.expect_sym("(", "`(` opening the arguments of the action")?;
        let mut args = Vec::new();
        if !self.is_sym(")")? {
            loop {
                let (t, start, _) = self.next()?;
                args.push(match t {
                    Tok::Name(n) if !KEYWORDS.contains(&n.as_str()) => Arg::Name(n),
                    Tok::Num(n) => Arg::Num(n),
                    Tok::Str(s) => Arg::Str(s),
                    Tok::Sym("-") => match self.next()? {
                        (Tok::Num(n), _, _) => Arg::Num(-n),
                        (other, s, _) => {
                            return Err(self.error_at(s, "a number after `-`", other.describe()))
                        }
                    },
                    other => {
                        return Err(self.error_at(
                            start,
                            "an argument (a variable, number or string)",
                            other.describe(),
                        ))
                    }
                });
                if self.is_sym(",")? {
                    self.next()?;
                } else {
                    break;
                }
            }
        }
        self.expect_sym(")", "`,` or `)` closing the arguments")?;
        Ok((name, args))
    }

    fn constraints(&mut self) -> Result<Vec<Relation>, SyntaxError> {
        let mut v = vec![self.relation()?];
        while self.is_kw("and")? {
            self.next()?;
            v.push(self.relation()?);
        }
        Ok(v)
    }

    fn relation(&mut self) -> Result<Relation, SyntaxError> {
        let lhs = self.expr()?.0;
        let (t, start, _) = self.next()?;
        let cmp = match t {
            Tok::Sym("<=") => Cmp::Le,
            Tok::Sym("<") => Cmp::Lt,
            Tok::Sym("=") => Cmp::Eq,
            Tok::Sym("!=") => Cmp::Ne,
            Tok::Sym(">=") => Cmp::Ge,
            Tok::Sym(">") => Cmp::Gt,
            other => {
                return Err(self.error_at(start, "a comparison (<= < = != >= >)", other.describe()))
            }
        };
        let rhs = self.expr()?.0;
        Ok(Relation { lhs, cmp, rhs })
    }

    /// An expression and the depth of its tree.
    fn expr(&mut self) -> Result<(Expr, usize), SyntaxError> {
        let (mut e, mut d) = self.term()?;
        loop {
            let op = if self.is_sym("+")? {
                Op::Add
            } else if self.is_sym("-")? {
                Op::Sub
            } else {
                return Ok((e, d));
            };
            self.next()?;
            let (b, db) = self.term()?;
            (e, d) = self.deeper(Expr::bin(op, e, b), d.max(db) + 1)?;
        }
    }

    fn term(&mut self) -> Result<(Expr, usize), SyntaxError> {
        let (mut e, mut d) = self.factor()?;
        loop {
            let op = if self.is_sym("*")? {
                Op::Mul
            } else if self.is_sym("/")? {
                Op::Div
            } else {
                return Ok((e, d));
            };
            self.next()?;
            let (b, db) = self.factor()?;
            (e, d) = self.deeper(Expr::bin(op, e, b), d.max(db) + 1)?;
        }
    }

    fn factor(&mut self) -> Result<(Expr, usize), SyntaxError> {
        // Parentheses nest the parser without deepening the tree: count both.
        if self.nesting >= MAX_DEPTH {
            return Err(self.too_deep("expression nesting"));
        }
        self.nesting += 1;
        let f = self.factor_inner();
        self.nesting -= 1;
        f
    }

    fn factor_inner(&mut self) -> Result<(Expr, usize), SyntaxError> {
        let (t, start, _) = self.next()?;
        match t {
            Tok::Num(n) => Ok((Expr::Num(n), 1)),
            Tok::Sym("-") => {
                let (e, d) = self.factor()?;
                self.deeper(Expr::Neg(Box::new(e)), d + 1)
            }
            Tok::Sym("(") => {
                let e = self.expr()?;
                self.expect_sym(")", "`)` closing the parenthesis")?;
                Ok(e)
            }
            Tok::Name(n) if !KEYWORDS.contains(&n.as_str()) => {
                if self.is_sym("(")? {
                    self.next()?;
                    let mut args = Vec::new();
                    let mut d = 0;
                    if !self.is_sym(")")? {
                        loop {
                            let (a, da) = self.expr()?;
                            args.push(a);
                            d = d.max(da);
                            if !self.is_sym(",")? {
                                break;
                            }
                            self.next()?;
                        }
                    }
                    self.expect_sym(")", "`,` or `)` closing the function arguments")?;
                    self.deeper(Expr::Call(n, args), d + 1)
                } else {
                    Ok((Expr::Name(n), 1))
                }
            }
            other => Err(self.error_at(
                start,
                "an expression (a number, variable, function call or `(`)",
                other.describe(),
            )),
        }
    }
}

/// Does every undotted name of the clauses lie in the node's own scope? Names that only
/// appear as a platform value (`N.P = uav1`) do not count.
fn fits(node: &Node, rels: &[Relation]) -> bool {
    // A set: a node's scope and its clauses both grow with its children (a `with` list of
    // every child's times and a clause on each), and a scan of the list per name is
    // quadratic in them.
    let scope = node.scope();
    let scope: std::collections::HashSet<&str> = scope.iter().map(String::as_str).collect();
    rels.iter().all(|r| {
        // A constraint on platform variables names nodes (dotted) and platforms, which
        // are in no node's scope: it fits anywhere.
        if crate::semantics::platform_relation(r).is_some() {
            return true;
        }
        let mut names = Vec::new();
        r.lhs.names(&mut names);
        r.rhs.names(&mut names);
        names
            .iter()
            .all(|n| n.contains('.') || scope.contains(n.as_str()))
    })
}

/// `X.P = value` with a bare value name (a platform).
fn platform_value(r: &Relation) -> Option<(&str, &str)> {
    match (&r.lhs, r.cmp, &r.rhs) {
        (Expr::Name(x), Cmp::Eq, Expr::Name(v)) if x.ends_with(".P") && !v.contains('.') => {
            Some((&x[..x.len() - 2], v))
        }
        _ => None,
    }
}

/// `X.P = Y.P`.
fn platform_link(r: &Relation) -> Option<(&str, &str)> {
    match (&r.lhs, r.cmp, &r.rhs) {
        (Expr::Name(x), Cmp::Eq, Expr::Name(y)) if x.ends_with(".P") && y.ends_with(".P") => {
            Some((&x[..x.len() - 2], &y[..y.len() - 2]))
        }
        _ => None,
    }
}

/// Moves a node's own `N.P = value` and `N.P = M.P` clauses into `platform` and `compound`.
fn resolve_platforms(root: &mut Node) {
    let mut assignments = Vec::new();
    let mut links = Vec::new();
    fn collect(n: &mut Node, a: &mut Vec<(String, String)>, l: &mut Vec<(String, String)>) {
        let me = n.name.clone();
        n.constraints.retain(|r| {
            if let Some((x, v)) = platform_value(r) {
                if x == me {
                    a.push((me.clone(), v.to_string()));
                    return false;
                }
            }
            if let Some((x, y)) = platform_link(r) {
                if x == me {
                    l.push((me.clone(), y.to_string()));
                    return false;
                }
            }
            true
        });
        for c in n.children_mut() {
            collect(c, a, l);
        }
    }
    collect(root, &mut assignments, &mut links);
    for (n, v) in assignments {
        if let Some(node) = root.find_mut(&n) {
            node.platform = Some(v);
        }
    }
    for (n, m) in links {
        if root.find(&m).is_none() {
            continue;
        }
        let group = root
            .find(&m)
            .and_then(|x| x.compound.clone())
            .unwrap_or_else(|| m.clone());
        if let Some(node) = root.find_mut(&m) {
            node.compound = Some(group.clone());
        }
        if let Some(node) = root.find_mut(&n) {
            node.compound = Some(group);
        }
    }
}

/// Prints a TST in canonical form; [`parse`] reads it back to the same tree.
pub fn print(node: &Node) -> String {
    let mut out = String::new();
    write_node(&mut out, node, 0, false);
    out.push('\n');
    out
}

fn write_arg(out: &mut String, a: &Arg) {
    match a {
        Arg::Name(n) => out.push_str(n),
        Arg::Num(n) => {
            let _ = write!(out, "{n}");
        }
        Arg::Str(s) => {
            let _ = write!(out, "\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""));
        }
    }
}

/// The clauses a node prints: its constraints, then its platform and compound links.
fn own_clauses(node: &Node) -> Vec<String> {
    let mut v: Vec<String> = node.constraints.iter().map(|r| r.to_string()).collect();
    if let Some(p) = &node.platform {
        v.push(format!("{}.P = {p}", node.name));
    }
    if let Some(g) = &node.compound {
        if *g != node.name {
            v.push(format!("{}.P = {g}.P", node.name));
        }
    }
    v
}

/// Would a clause of `parent`, printed after its last child, attach to a node of the last
/// child's closing chain instead?
fn needs_braces(parent: &Node, last: &Node) -> bool {
    if parent.constraints.is_empty()
        && parent.platform.is_none()
        && parent.compound.as_ref().is_none_or(|g| *g == parent.name)
    {
        return false;
    }
    let mut chain = vec![last];
    let mut cur = last;
    while let Some(c) = cur.children().last().copied() {
        chain.push(c);
        cur = c;
    }
    let rels: Vec<Relation> = match crate::syntax::parse_clauses(&own_clauses(parent).join(" and "))
    {
        Ok(r) => r,
        Err(_) => return true,
    };
    chain
        .iter()
        .any(|n| rels.iter().any(|r| fits(n, std::slice::from_ref(r))))
}

/// Parses one arithmetic expression in the syntax of `where` clauses (a resource model's
/// duration, say).
pub fn parse_expr(text: &str) -> Result<Expr, SyntaxError> {
    let mut p = Parser::new(text);
    let e = p.expr()?.0;
    let (t, start, _) = p.peek()?;
    if t != Tok::Eof {
        return Err(p.error_at(
            start,
            "an operator or the end of the expression",
            t.describe(),
        ));
    }
    Ok(e)
}

/// Parses `rel and rel ...` (used by the printer to test its own output).
fn parse_clauses(text: &str) -> Result<Vec<Relation>, SyntaxError> {
    let mut p = Parser::new(text);
    p.constraints()
}

/// Writes a loop body or else branch on the next lines, in braces if the owner's clauses
/// would otherwise attach inside it.
fn write_body(out: &mut String, owner: &Node, body: &Node, indent: usize, closed: bool) {
    let pad = "  ".repeat(indent);
    if needs_braces(owner, body) {
        out.push_str(" {\n");
        write_node(out, body, indent + 1, false);
        let _ = write!(out, "\n{pad}}}");
    } else {
        out.push('\n');
        write_node(out, body, indent + 1, closed);
    }
}

/// Writes `node`. `closed` says that a `;` follows, which would continue any list left open
/// at the end of the node's text: such a list is braced, unless the node's own clauses
/// (which attach to it and so close everything below) come last.
fn write_node(out: &mut String, node: &Node, indent: usize, closed: bool) {
    let has_clauses = !own_clauses(node).is_empty();
    let closed = closed && !has_clauses;
    let pad = "  ".repeat(indent);
    out.push_str(&pad);
    out.push_str(&node.name);
    if !node.params.is_empty() {
        let _ = write!(out, "({})", node.params.join(", "));
    }
    out.push_str(" =");
    if !node.with.is_empty() {
        let _ = write!(out, " with {}", node.with.join(", "));
    }
    match &node.task {
        Task::Sequence(children) | Task::Concurrent(children) => {
            out.push_str(if matches!(node.task, Task::Sequence(_)) {
                " sequence"
            } else {
                " concurrent"
            });
            let braces = closed || children.last().is_some_and(|l| needs_braces(node, l));
            if braces {
                out.push_str(" {");
            }
            for (i, c) in children.iter().enumerate() {
                out.push('\n');
                let more = i + 1 < children.len();
                write_node(out, c, indent + 1, more);
                if more {
                    out.push(';');
                }
            }
            if braces {
                out.push('\n');
                out.push_str(&pad);
                out.push('}');
            }
        }
        Task::Loop { condition, body } => {
            let _ = write!(out, " while {}", condition.to_fipa_string());
            write_body(out, node, body, indent, closed);
        }
        Task::Select {
            condition,
            then,
            otherwise,
        } => {
            let _ = write!(out, " if {}\n{pad}then\n", condition.to_fipa_string());
            write_node(out, then, indent + 1, false);
            let _ = write!(out, "\n{pad}else");
            write_body(out, node, otherwise, indent, closed);
        }
        Task::Goal { name, args } | Task::Action { name, args } => {
            if matches!(node.task, Task::Goal { .. }) {
                out.push_str(" goal");
            }
            let _ = write!(out, " {name}(");
            for (i, a) in args.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                write_arg(out, a);
            }
            out.push(')');
        }
    }
    let clauses = own_clauses(node);
    if !clauses.is_empty() {
        let _ = write!(out, "\n{pad}where {}", clauses.join(" and "));
    }
}
