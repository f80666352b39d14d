//! One formula: parsed from its text into a postfix program over the model's states and
//! parameters, evaluated on any [`Scalar`] with a fixed stack (no allocation per evaluation).
//!
//! Grammar: `+ − * / ^` (`^` binds tightest and to the right; an integer exponent is a product,
//! a real one `e^{y·ln x}`), unary minus, parentheses, numbers (`1`, `2.5`, `5e5`), names (the
//! states, the parameters, the constants `pi` and `e`) and the functions `sqrt exp ln sin cos
//! tan tanh atan abs sign` (one argument) and `min max` (two).

use alloc::string::{String, ToString};
use alloc::vec::Vec;

use crate::ad::Scalar;

/// The deepest a formula's evaluation stack may get (nested parentheses and operands).
pub const MAX_DEPTH: usize = 64;

/// The longest formula, in characters.
pub const MAX_FORMULA_CHARS: usize = 4096;

/// A one-argument function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Func1 {
    /// √x.
    Sqrt,
    /// eˣ.
    Exp,
    /// ln x.
    Ln,
    /// sin x.
    Sin,
    /// cos x.
    Cos,
    /// tan x.
    Tan,
    /// tanh x.
    Tanh,
    /// atan x.
    Atan,
    /// |x|.
    Abs,
    /// sign x.
    Sign,
}

/// The functions by name, with their argument counts.
pub const FUNCTIONS: &[(&str, usize)] = &[
    ("sqrt", 1),
    ("exp", 1),
    ("ln", 1),
    ("sin", 1),
    ("cos", 1),
    ("tan", 1),
    ("tanh", 1),
    ("atan", 1),
    ("abs", 1),
    ("sign", 1),
    ("min", 2),
    ("max", 2),
];

/// The constants by name.
pub const CONSTANTS: &[(&str, f64)] = &[("pi", core::f64::consts::PI), ("e", core::f64::consts::E)];

/// One instruction of a program.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    /// Push a constant.
    Const(f64),
    /// Push state `i`.
    State(usize),
    /// Push parameter `i`.
    Param(usize),
    /// `a + b`.
    Add,
    /// `a − b`.
    Sub,
    /// `a · b`.
    Mul,
    /// `a / b`.
    Div,
    /// `−a`.
    Neg,
    /// `aⁿ`.
    PowI(i32),
    /// `aᵇ`.
    Pow,
    /// `f(a)`.
    Call(Func1),
    /// `min(a, b)`.
    Min,
    /// `max(a, b)`.
    Max,
}

/// A formula compiled: what it reads and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    /// The text as written.
    pub text: String,
    ops: Vec<Op>,
    /// The deepest its stack gets (the evaluation's stack is sized by it, not zeroed at
    /// [`MAX_DEPTH`] entries on every call).
    depth: usize,
}

/// Why a formula was refused: what, and at which character (1-based column of the text).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// The 1-based column (in characters) where it went wrong.
    pub column: usize,
    /// What is wrong and what is allowed.
    pub message: String,
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Name(String),
    Sym(char),
}

/// The names a formula may use: the states and the parameters, in their order.
pub struct Names<'a> {
    /// State names.
    pub states: &'a [String],
    /// Parameter names.
    pub params: &'a [String],
}

fn tokens(text: &str) -> Result<Vec<(usize, Tok)>, ParseError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let col = i + 1;
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit))
        {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    i = j;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let s: String = chars[start..i].iter().collect();
            let v = s.parse::<f64>().map_err(|_| ParseError {
                column: col,
                message: alloc::format!("`{s}` is not a number"),
            })?;
            out.push((col, Tok::Num(v)));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push((col, Tok::Name(chars[start..i].iter().collect())));
        } else if "+-*/^(),".contains(c) {
            out.push((col, Tok::Sym(c)));
            i += 1;
        } else {
            return Err(ParseError {
                column: col,
                message: alloc::format!(
                    "`{c}` is not allowed; a formula has numbers, names, + - * / ^, parentheses, commas"
                ),
            });
        }
    }
    Ok(out)
}

struct Parser<'a> {
    toks: Vec<(usize, Tok)>,
    at: usize,
    /// How deep the parse is nested (parentheses, arguments, unary minus, exponents).
    depth: usize,
    end_col: usize,
    names: &'a Names<'a>,
    ops: Vec<Op>,
}

impl Parser<'_> {
    fn col(&self) -> usize {
        self.toks.get(self.at).map_or(self.end_col, |t| t.0)
    }
    fn err<T>(&self, message: impl Into<String>) -> Result<T, ParseError> {
        Err(ParseError {
            column: self.col(),
            message: message.into(),
        })
    }
    fn peek_sym(&self, c: char) -> bool {
        matches!(self.toks.get(self.at), Some((_, Tok::Sym(s))) if *s == c)
    }
    fn expect(&mut self, c: char, what: &str) -> Result<(), ParseError> {
        if self.peek_sym(c) {
            self.at += 1;
            Ok(())
        } else {
            self.err(alloc::format!("expected `{c}` {what}"))
        }
    }

    /// One level deeper, refused beyond [`MAX_DEPTH`].
    fn deeper(&mut self) -> Result<(), ParseError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return self.err(alloc::format!(
                "nested too deep; at most {MAX_DEPTH} levels"
            ));
        }
        Ok(())
    }

    /// sum := term (('+'|'-') term)*
    fn sum(&mut self) -> Result<(), ParseError> {
        self.deeper()?;
        let r = self.sum_inner();
        self.depth -= 1;
        r
    }

    fn sum_inner(&mut self) -> Result<(), ParseError> {
        self.term()?;
        while self.peek_sym('+') || self.peek_sym('-') {
            let add = self.peek_sym('+');
            self.at += 1;
            self.term()?;
            self.ops.push(if add { Op::Add } else { Op::Sub });
        }
        Ok(())
    }

    /// term := unary (('*'|'/') unary)*
    fn term(&mut self) -> Result<(), ParseError> {
        self.unary()?;
        while self.peek_sym('*') || self.peek_sym('/') {
            let mul = self.peek_sym('*');
            self.at += 1;
            self.unary()?;
            self.ops.push(if mul { Op::Mul } else { Op::Div });
        }
        Ok(())
    }

    /// unary := '-' unary | power
    fn unary(&mut self) -> Result<(), ParseError> {
        if !(self.peek_sym('-') || self.peek_sym('+')) {
            return self.power();
        }
        self.deeper()?;
        let neg = self.peek_sym('-');
        self.at += 1;
        let r = self.unary();
        if neg && r.is_ok() {
            self.ops.push(Op::Neg);
        }
        self.depth -= 1;
        r
    }

    /// power := atom ('^' unary)?   (right-associative: `a^b^c = a^(b^c)`, `a^-1` allowed;
    /// each exponent is one level deeper, so a tower `2^2^…^2` is held to [`MAX_DEPTH`] as
    /// nested parentheses are)
    fn power(&mut self) -> Result<(), ParseError> {
        self.atom()?;
        if self.peek_sym('^') {
            self.at += 1;
            let mark = self.ops.len();
            self.deeper()?;
            let r = self.unary();
            self.depth -= 1;
            r?;
            // An integer constant exponent is a product (any sign of the base).
            let small_int = |k: f64| {
                let i = k as i32;
                (i as f64 == k && (-64..=64).contains(&i)).then_some(i)
            };
            // A constant exponent is computed now (`3^2` in `2^3^2` is 9, so `2^9` a product),
            // on a stack its depth fits: an exponent deeper than [`MAX_DEPTH`] is left as it
            // is, for the depth check of the whole formula to refuse.
            let folded_depth = depth(&self.ops[mark..]).filter(|d| *d <= MAX_DEPTH);
            if let Some(d) = folded_depth
                && self.ops.len() > mark + 1
                && !self.ops[mark..]
                    .iter()
                    .any(|o| matches!(o, Op::State(_) | Op::Param(_)))
            {
                let p = Program {
                    text: String::new(),
                    depth: d,
                    ops: self.ops[mark..].to_vec(),
                };
                let v = p.eval::<f64>(&[], &[]);
                if v.is_finite() {
                    self.ops.truncate(mark);
                    self.ops.push(Op::Const(v));
                }
            }
            let exponent = match self.ops[mark..] {
                [Op::Const(k)] => small_int(k),
                [Op::Const(k), Op::Neg] => small_int(k).map(|i| -i),
                _ => None,
            };
            if let Some(i) = exponent {
                self.ops.truncate(mark);
                self.ops.push(Op::PowI(i));
                return Ok(());
            }
            self.ops.push(Op::Pow);
        }
        Ok(())
    }

    fn atom(&mut self) -> Result<(), ParseError> {
        let Some((col, tok)) = self.toks.get(self.at).cloned() else {
            return self.err("the formula ends where a number, a name or `(` is due");
        };
        self.at += 1;
        match tok {
            Tok::Num(v) => self.ops.push(Op::Const(v)),
            Tok::Sym('(') => {
                self.sum()?;
                self.expect(')', "to close the parenthesis")?;
            }
            Tok::Sym(c) => {
                self.at -= 1;
                return self.err(alloc::format!("`{c}` where a number, a name or `(` is due"));
            }
            Tok::Name(name) => self.name(col, &name)?,
        }
        Ok(())
    }

    fn name(&mut self, col: usize, name: &str) -> Result<(), ParseError> {
        if let Some(&(_, args)) = FUNCTIONS.iter().find(|(f, _)| *f == name) {
            if !self.peek_sym('(') {
                return Err(ParseError {
                    column: col,
                    message: alloc::format!("`{name}` is a function: write {name}(…)"),
                });
            }
            self.at += 1;
            self.sum()?;
            for _ in 1..args {
                self.expect(
                    ',',
                    &alloc::format!("between the {args} arguments of {name}"),
                )?;
                self.sum()?;
            }
            self.expect(')', &alloc::format!("after {name}'s {args} argument(s)"))?;
            self.ops.push(match name {
                "min" => Op::Min,
                "max" => Op::Max,
                _ => Op::Call(match name {
                    "sqrt" => Func1::Sqrt,
                    "exp" => Func1::Exp,
                    "ln" => Func1::Ln,
                    "sin" => Func1::Sin,
                    "cos" => Func1::Cos,
                    "tan" => Func1::Tan,
                    "tanh" => Func1::Tanh,
                    "atan" => Func1::Atan,
                    "abs" => Func1::Abs,
                    _ => Func1::Sign,
                }),
            });
            return Ok(());
        }
        if let Some(i) = self.names.states.iter().position(|s| s == name) {
            self.ops.push(Op::State(i));
        } else if let Some(i) = self.names.params.iter().position(|s| s == name) {
            self.ops.push(Op::Param(i));
        } else if let Some(&(_, v)) = CONSTANTS.iter().find(|(c, _)| *c == name) {
            self.ops.push(Op::Const(v));
        } else {
            return Err(ParseError {
                column: col,
                message: alloc::format!(
                    "unknown name `{name}`; a formula may use the states ({}), the parameters ({}), \
                     pi, e and the functions {}",
                    list(self.names.states),
                    list(self.names.params),
                    FUNCTIONS.iter().map(|f| f.0).collect::<Vec<_>>().join(", ")
                ),
            });
        }
        Ok(())
    }
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

/// The stack depth `ops` reach, or `None` if they do not leave exactly one value.
fn depth(ops: &[Op]) -> Option<usize> {
    let (mut d, mut max) = (0usize, 0usize);
    for op in ops {
        match op {
            Op::Const(_) | Op::State(_) | Op::Param(_) => d += 1,
            Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Pow | Op::Min | Op::Max => {
                d = d.checked_sub(1)?
            }
            Op::Neg | Op::PowI(_) | Op::Call(_) => {}
        }
        max = max.max(d);
    }
    (d == 1).then_some(max)
}

impl Program {
    /// Parses `text` against the model's `names`.
    pub fn parse(text: &str, names: &Names<'_>) -> Result<Self, ParseError> {
        let chars = text.chars().count();
        if chars > MAX_FORMULA_CHARS {
            return Err(ParseError {
                column: MAX_FORMULA_CHARS + 1,
                message: alloc::format!(
                    "{chars} characters; a formula may have at most {MAX_FORMULA_CHARS}"
                ),
            });
        }
        let toks = tokens(text)?;
        if toks.is_empty() {
            return Err(ParseError {
                column: 1,
                message: "empty; write a formula (`0` for none)".into(),
            });
        }
        let mut p = Parser {
            toks,
            at: 0,
            depth: 0,
            end_col: chars + 1,
            names,
            ops: Vec::new(),
        };
        p.sum()?;
        if p.at < p.toks.len() {
            return p.err("unexpected here: an operator (+ - * / ^) or the end is due");
        }
        match depth(&p.ops) {
            Some(d) if d <= MAX_DEPTH => Ok(Self {
                text: text.to_string(),
                ops: p.ops,
                depth: d,
            }),
            _ => Err(ParseError {
                column: 1,
                message: alloc::format!("nested too deep; at most {MAX_DEPTH} levels"),
            }),
        }
    }

    /// Whether the formula reads state `i`.
    pub fn reads_state(&self, i: usize) -> bool {
        self.ops.contains(&Op::State(i))
    }

    /// Whether the formula reads parameter `i`.
    pub fn reads_param(&self, i: usize) -> bool {
        self.ops.contains(&Op::Param(i))
    }

    /// The state it is, if the formula is a state's name alone.
    pub fn as_state(&self) -> Option<usize> {
        match self.ops.as_slice() {
            [Op::State(i)] => Some(*i),
            _ => None,
        }
    }

    /// Its value at the states `x` with the parameters `params`.
    #[inline]
    pub fn eval<S: Scalar>(&self, x: &[S], params: &[f64]) -> S {
        match self.depth {
            0..=8 => self.eval_on::<S, 8>(x, params),
            9..=16 => self.eval_on::<S, 16>(x, params),
            _ => self.eval_on::<S, MAX_DEPTH>(x, params),
        }
    }

    /// [`Program::eval`] on a stack of `D` entries (at least the program's depth).
    #[inline]
    fn eval_on<S: Scalar, const D: usize>(&self, x: &[S], params: &[f64]) -> S {
        let mut stack = [S::cst(0.0); D];
        let mut n = 0;
        for op in &self.ops {
            match *op {
                Op::Const(c) => {
                    stack[n] = S::cst(c);
                    n += 1;
                }
                Op::State(i) => {
                    stack[n] = x[i];
                    n += 1;
                }
                Op::Param(i) => {
                    stack[n] = S::cst(params[i]);
                    n += 1;
                }
                Op::Neg => stack[n - 1] = -stack[n - 1],
                Op::PowI(k) => stack[n - 1] = stack[n - 1].powi(k),
                Op::Call(f) => {
                    let a = stack[n - 1];
                    stack[n - 1] = match f {
                        Func1::Sqrt => a.sqrt(),
                        Func1::Exp => a.exp(),
                        Func1::Ln => a.ln(),
                        Func1::Sin => a.sin(),
                        Func1::Cos => a.cos(),
                        Func1::Tan => a.tan(),
                        Func1::Tanh => a.tanh(),
                        Func1::Atan => a.atan(),
                        Func1::Abs => a.abs(),
                        Func1::Sign => a.sign(),
                    };
                }
                bin => {
                    n -= 1;
                    let (a, b) = (stack[n - 1], stack[n]);
                    stack[n - 1] = match bin {
                        Op::Add => a + b,
                        Op::Sub => a - b,
                        Op::Mul => a * b,
                        Op::Div => a / b,
                        Op::Pow => a.powf(b),
                        Op::Min => a.min(b),
                        _ => a.max(b),
                    };
                }
            }
        }
        stack[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::format;
    use alloc::vec;

    fn names() -> (Vec<String>, Vec<String>) {
        (vec!["x".into(), "v".into()], vec!["m".into(), "k3".into()])
    }

    fn eval(text: &str, x: [f64; 2]) -> Result<f64, ParseError> {
        let (s, p) = names();
        let prog = Program::parse(
            text,
            &Names {
                states: &s,
                params: &p,
            },
        )?;
        Ok(prog.eval(&x, &[2.0, 5e5]))
    }

    #[test]
    fn the_grammar_evaluates_as_written() {
        let ok = |t: &str, want: f64| {
            let got = eval(t, [0.1, -3.0]).unwrap();
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{t}: {got} vs {want}"
            );
        };
        ok("(-5*v - 100*x - k3*x^3)/m", (15.0 - 10.0 - 500.0) / 2.0);
        ok("2^3^2", 512.0);
        assert_eq!(eval("2^3^2", [0.0, 0.0]).unwrap(), 512.0);
        ok("-x^2", -0.01);
        ok("x^-2", 100.0);
        ok("x^2.5 + 1", 0.1_f64.powf(2.5) + 1.0);
        ok("min(x, v) + max(x, v)", -3.0 + 0.1);
        ok(
            "sqrt(4) * exp(0) + ln(e) + sin(pi/2) + cos(0) + atan(1)*4/pi",
            2.0 + 1.0 + 1.0 + 1.0 + 1.0,
        );
        ok("abs(v) * sign(v) + tanh(0) + tan(0)", -3.0);
        ok("1.5e2 + .5", 150.5);
    }

    #[test]
    fn every_refusal_names_its_column() {
        let bad = |t: &str, col: usize, says: &str| {
            let e = eval(t, [0.0, 0.0]).unwrap_err();
            assert_eq!(e.column, col, "{t}: {e:?}");
            assert!(e.message.contains(says), "{t}: {e:?}");
        };
        bad("x + y", 5, "unknown name `y`");
        bad("x +", 4, "ends where");
        bad("(x + v", 7, "expected `)`");
        bad("sin x", 1, "is a function");
        bad("max(x)", 6, "between the 2 arguments");
        bad("x $ v", 3, "`$` is not allowed");
        bad("x v", 3, "unexpected here");
        bad("", 1, "empty");
        bad("*x", 1, "`*` where");
        let deep = "(".repeat(70) + "x" + &")".repeat(70);
        bad(&deep, 65, "nested too deep");
        bad(&"-".repeat(100), 64, "nested too deep");
    }

    #[test]
    fn towers_of_constant_powers_are_refused_as_nested_too_deep_not_folded() {
        // 69 twos (137 characters): the tower that panicked in the constant folding.
        let tower = |n: usize| vec!["2"; n].join("^");
        let e = eval(&tower(69), [0.0, 0.0]).unwrap_err();
        assert!(e.message.contains("nested too deep"), "{e:?}");
        assert_eq!(tower(69).len(), 137);
        // Every length from the deepest allowed on: refused, never a panic.
        for n in 60..200 {
            match eval(&tower(n), [0.0, 0.0]) {
                Ok(v) => assert!(n <= MAX_DEPTH && v == f64::INFINITY, "{n}: {v}"),
                Err(e) => assert!(e.message.contains("nested too deep"), "{n}: {e:?}"),
            }
        }
        // Short towers fold to the number they are: 2^2^2^2 = 2^16.
        assert_eq!(eval(&tower(4), [0.0, 0.0]).unwrap(), 65536.0);
        assert_eq!(eval("x^2^3", [2.0, 0.0]).unwrap(), 256.0);
        // A constant exponent whose stack is deeper than its nesting (two operands a level):
        // within the nesting limit, beyond the stack's; refused, not folded on too small a stack.
        let mut inner = String::from("1");
        for _ in 0..40 {
            inner = format!("1+1*({inner})");
        }
        let e = eval(&format!("x^({inner})"), [1.0, 0.0]).unwrap_err();
        assert!(e.message.contains("nested too deep"), "{e:?}");
        // The same with a state in it is refused alike (nothing is folded there).
        let e = eval(&format!("x^({})", inner.replacen('1', "x", 1)), [1.0, 0.0]).unwrap_err();
        assert!(e.message.contains("nested too deep"), "{e:?}");
    }
}
