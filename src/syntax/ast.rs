//! The syntax tree: every node keeps its [`Span`].

use crate::diag::Span;

use std::sync::Arc;

#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cmp {
    Ge,
    Le,
    Gt,
    Lt,
    Eq,
}

impl Cmp {
    pub fn as_str(self) -> &'static str {
        match self {
            Cmp::Ge => ">=",
            Cmp::Le => "<=",
            Cmp::Gt => ">",
            Cmp::Lt => "<",
            Cmp::Eq => "=",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Add,
    Sub,
    Mul,
    Div,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number with an optional unit as written (`20`, `20 m/s`).
    Quantity {
        number: f64,
        /// The number as written, kept only when it is not finite (for the
        /// message): a long list of numbers allocates nothing for it.
        text: Box<str>,
        /// Boxed: most numbers in a long list carry none, and the
        /// expression node stays small.
        unit: Option<Box<Ident>>,
    },
    Str(String),
    /// A name or a dotted path.
    Path(Vec<Ident>),
    // Sequences are shared, not copied: the compiler clones statements
    // (a scenario's items, a merge, a block's fields), and a long list or
    // chain cloned that way cost 150 MB a copy in a 4 MiB file. `Arc<Vec>`
    // rather than `Arc<[T]>`: the parser's vector moves in without a copy.
    Tuple(Arc<Vec<Expr>>),
    List(Arc<Vec<Expr>>),
    /// `-e`, counted (`--e` is `e`): flat, so long chains cannot overflow.
    Neg {
        count: usize,
        expr: Box<Expr>,
    },
    /// `a op b op c ...` at one precedence level, kept flat.
    Chain {
        first: Box<Expr>,
        rest: Arc<Vec<(Op, Expr)>>,
    },
    Paren(Box<Expr>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SweepKind {
    List(Arc<Vec<Expr>>),
    Range { from: Box<Expr>, to: Box<Expr>, step: Option<Box<Expr>> },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    pub kind: SweepKind,
    pub span: Span,
}

/// A statement argument: `>= 8 dB`, `sweep 1..5`, `zeng.rotary_wing`.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub cmp: Option<(Cmp, Span)>,
    pub value: Value,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Expr(Expr),
    Sweep(Box<Sweep>),
}

impl Value {
    pub fn span(&self) -> Span {
        match self {
            Value::Expr(e) => e.span,
            Value::Sweep(s) => s.span,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Modifier {
    pub keyword: Ident,
    pub arg: Option<Arg>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    pub head: Ident,
    pub arg: Option<Arg>,
    pub modifiers: Vec<Modifier>,
    pub block: Option<Block>,
    pub span: Span,
}

impl Stmt {
    pub fn modifier(&self, kw: &str) -> Option<&Modifier> {
        self.modifiers.iter().find(|m| m.keyword.name == kw)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Let {
    pub name: Ident,
    pub value: Value,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    Stmt(Stmt),
    Let(Let),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub items: Vec<Item>,
    pub span: Span,
}

/// A parsed file. Bad lines were reported as diagnostics and left out.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    pub items: Vec<Item>,
}
