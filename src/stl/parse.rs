//! The text syntax: [`ParseError`], the parser behind `str::parse::<Formula>()`
//! and the canonical printer behind `Display for Formula`.
//!
//! Grammar (unary operators bind tightest, then `U`, then `&`, then `|`):
//! ```text
//! formula := or
//! or      := and ("|" and)*
//! and     := until ("&" until)*
//! until   := unary ("U" interval unary)?        // chains need parentheses
//! unary   := "!" unary | "F" interval unary | "G" interval unary | atom
//! atom    := "true" | "false" | IDENT | "(" formula ")"
//! interval:= "[" INT "," INT "]"                // integer steps, a <= b
//! IDENT   := [A-Za-z_][A-Za-z0-9_]*  except F, G, U, true, false
//! ```
//! `a & b & c` is one n-ary conjunction; `(a & b) & c` keeps the nesting.

use std::fmt;
use std::str::FromStr;

use super::formula::{Formula, Interval};

/// Deepest nesting the parser accepts; deeper input is an error, not a stack overflow.
pub const MAX_DEPTH: usize = 256;

/// A formula text that does not parse: where, what was expected, what was found.
///
/// `Display` shows the offending line with a caret under the spot:
/// ```text
/// expected `]`, found `inA` at line 1, column 7
///   F[0,5 inA
///         ^
/// ```
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct ParseError {
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
    /// What the parser expected there.
    pub expected: String,
    /// What it found (a token, or "end of input").
    pub found: String,
    /// The text of the offending line.
    pub line_text: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "expected {}, found {} at line {}, column {}",
            self.expected, self.found, self.line, self.column
        )?;
        writeln!(f, "  {}", self.line_text)?;
        write!(f, "  {}^", " ".repeat(self.column.saturating_sub(1)))
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    LParen,
    RParen,
    LBracket,
    RBracket,
    Comma,
    Bang,
    Amp,
    Pipe,
    KwF,
    KwG,
    KwU,
    KwTrue,
    KwFalse,
    Ident(String),
    Int(u32),
    Eof,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::LParen => "`(`".into(),
            Tok::RParen => "`)`".into(),
            Tok::LBracket => "`[`".into(),
            Tok::RBracket => "`]`".into(),
            Tok::Comma => "`,`".into(),
            Tok::Bang => "`!`".into(),
            Tok::Amp => "`&`".into(),
            Tok::Pipe => "`|`".into(),
            Tok::KwF => "`F`".into(),
            Tok::KwG => "`G`".into(),
            Tok::KwU => "`U`".into(),
            Tok::KwTrue => "`true`".into(),
            Tok::KwFalse => "`false`".into(),
            Tok::Ident(s) => format!("`{s}`"),
            Tok::Int(n) => format!("`{n}`"),
            Tok::Eof => "end of input".into(),
        }
    }
}

struct Spanned {
    tok: Tok,
    /// Byte offset of the token's first character.
    offset: usize,
}

struct Parser<'a> {
    text: &'a str,
    toks: Vec<Spanned>,
    pos: usize,
    depth: usize,
}

fn lex(text: &str) -> Result<Vec<Spanned>, ParseError> {
    let mut toks = Vec::new();
    let mut iter = text.char_indices().peekable();
    while let Some(&(offset, c)) = iter.peek() {
        let single = match c {
            '(' => Some(Tok::LParen),
            ')' => Some(Tok::RParen),
            '[' => Some(Tok::LBracket),
            ']' => Some(Tok::RBracket),
            ',' => Some(Tok::Comma),
            '!' => Some(Tok::Bang),
            '&' => Some(Tok::Amp),
            '|' => Some(Tok::Pipe),
            _ => None,
        };
        if let Some(tok) = single {
            iter.next();
            toks.push(Spanned { tok, offset });
        } else if c.is_whitespace() {
            iter.next();
        } else if c.is_ascii_digit() {
            let mut end = offset;
            while let Some(&(i, d)) = iter.peek() {
                if !d.is_ascii_digit() {
                    break;
                }
                end = i + d.len_utf8();
                iter.next();
            }
            let digits = &text[offset..end];
            let n = digits.parse::<u32>().map_err(|_| {
                error_at(text, offset, "an integer below 2^32", format!("`{digits}`"))
            })?;
            toks.push(Spanned {
                tok: Tok::Int(n),
                offset,
            });
        } else if c.is_ascii_alphabetic() || c == '_' {
            let mut end = offset;
            while let Some(&(i, d)) = iter.peek() {
                if !(d.is_ascii_alphanumeric() || d == '_') {
                    break;
                }
                end = i + d.len_utf8();
                iter.next();
            }
            let word = &text[offset..end];
            let tok = match word {
                "F" => Tok::KwF,
                "G" => Tok::KwG,
                "U" => Tok::KwU,
                "true" => Tok::KwTrue,
                "false" => Tok::KwFalse,
                _ => Tok::Ident(word.to_owned()),
            };
            toks.push(Spanned { tok, offset });
        } else {
            return Err(error_at(
                text,
                offset,
                "a formula token (`!`, `&`, `|`, `(`, `F[`, `G[`, `U[`, a predicate name)",
                format!("`{c}`"),
            ));
        }
    }
    toks.push(Spanned {
        tok: Tok::Eof,
        offset: text.len(),
    });
    Ok(toks)
}

fn error_at(text: &str, offset: usize, expected: &str, found: String) -> ParseError {
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = text[line_start..offset].chars().count() + 1;
    let line_text = text[line_start..].lines().next().unwrap_or("").to_owned();
    ParseError {
        line,
        column,
        expected: expected.to_owned(),
        found,
        line_text,
    }
}

impl Parser<'_> {
    fn peek(&self) -> &Tok {
        &self.toks[self.pos.min(self.toks.len() - 1)].tok
    }

    fn bump(&mut self) -> Tok {
        let tok = self.peek().clone();
        if self.pos < self.toks.len() - 1 {
            self.pos += 1;
        }
        tok
    }

    fn error(&self, expected: &str) -> ParseError {
        let spanned = &self.toks[self.pos.min(self.toks.len() - 1)];
        error_at(self.text, spanned.offset, expected, spanned.tok.describe())
    }

    fn expect(&mut self, tok: Tok, expected: &str) -> Result<(), ParseError> {
        if *self.peek() == tok {
            self.bump();
            Ok(())
        } else {
            Err(self.error(expected))
        }
    }

    fn enter(&mut self) -> Result<(), ParseError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.error(&format!("at most {MAX_DEPTH} levels of nesting")));
        }
        Ok(())
    }

    fn formula(&mut self) -> Result<Formula, ParseError> {
        self.enter()?;
        let mut args = vec![self.and()?];
        while *self.peek() == Tok::Pipe {
            self.bump();
            args.push(self.and()?);
        }
        self.depth -= 1;
        Ok(Formula::or(args))
    }

    fn and(&mut self) -> Result<Formula, ParseError> {
        let mut args = vec![self.until()?];
        while *self.peek() == Tok::Amp {
            self.bump();
            args.push(self.until()?);
        }
        Ok(Formula::and(args))
    }

    fn until(&mut self) -> Result<Formula, ParseError> {
        let left = self.unary()?;
        if *self.peek() != Tok::KwU {
            return Ok(left);
        }
        self.bump();
        let interval = self.interval()?;
        let right = self.unary()?;
        if *self.peek() == Tok::KwU {
            return Err(self.error(
                "`&`, `|`, `)` or end of input (chained Until is ambiguous: add parentheses)",
            ));
        }
        Ok(Formula::Until {
            interval,
            left: Box::new(left),
            right: Box::new(right),
        })
    }

    fn unary(&mut self) -> Result<Formula, ParseError> {
        self.enter()?;
        let f = match self.peek() {
            Tok::Bang => {
                self.bump();
                Formula::Not {
                    arg: Box::new(self.unary()?),
                }
            }
            Tok::KwF => {
                self.bump();
                let interval = self.interval()?;
                Formula::Eventually {
                    interval,
                    arg: Box::new(self.unary()?),
                }
            }
            Tok::KwG => {
                self.bump();
                let interval = self.interval()?;
                Formula::Always {
                    interval,
                    arg: Box::new(self.unary()?),
                }
            }
            _ => self.atom()?,
        };
        self.depth -= 1;
        Ok(f)
    }

    fn atom(&mut self) -> Result<Formula, ParseError> {
        match self.peek().clone() {
            Tok::KwTrue => {
                self.bump();
                Ok(Formula::True)
            }
            Tok::KwFalse => {
                self.bump();
                Ok(Formula::False)
            }
            Tok::Ident(name) => {
                self.bump();
                Ok(Formula::Pred { name })
            }
            Tok::LParen => {
                self.bump();
                let f = self.formula()?;
                self.expect(Tok::RParen, "`)` or an operator (`&`, `|`, `U[`)")?;
                Ok(f)
            }
            _ => {
                Err(self
                    .error("a formula (a predicate name, `true`, `false`, `!`, `F[`, `G[` or `(`)"))
            }
        }
    }

    fn interval(&mut self) -> Result<Interval, ParseError> {
        self.expect(Tok::LBracket, "`[` opening the time interval")?;
        let start = self.pos;
        let a = self.int("the interval's lower bound (an integer step)")?;
        self.expect(Tok::Comma, "`,` between the interval's bounds")?;
        let b = self.int("the interval's upper bound (an integer step)")?;
        self.expect(Tok::RBracket, "`]` closing the time interval")?;
        Interval::new(a, b).map_err(|_| {
            let offset = self.toks[start].offset;
            error_at(
                self.text,
                offset,
                "an interval [a,b] with a <= b",
                format!("[{a},{b}]"),
            )
        })
    }

    fn int(&mut self, expected: &str) -> Result<u32, ParseError> {
        match self.peek() {
            Tok::Int(n) => {
                let n = *n;
                self.bump();
                Ok(n)
            }
            _ => Err(self.error(expected)),
        }
    }
}

impl FromStr for Formula {
    type Err = ParseError;

    fn from_str(text: &str) -> Result<Formula, ParseError> {
        let toks = lex(text)?;
        let mut parser = Parser {
            text,
            toks,
            pos: 0,
            depth: 0,
        };
        let f = parser.formula()?;
        if *parser.peek() != Tok::Eof {
            return Err(parser.error("`&`, `|`, `U[` or end of input"));
        }
        Ok(f)
    }
}

/// Binding strength of a node as printed: `|` 0, `&` 1, `U` 2, unary and atoms 3.
fn precedence(f: &Formula) -> u8 {
    match f {
        Formula::Or { .. } => 0,
        Formula::And { .. } => 1,
        Formula::Until { .. } => 2,
        _ => 3,
    }
}

fn write_formula(f: &Formula, min_prec: u8, out: &mut fmt::Formatter<'_>) -> fmt::Result {
    let parens = precedence(f) < min_prec;
    if parens {
        out.write_str("(")?;
    }
    match f {
        Formula::True => out.write_str("true")?,
        Formula::False => out.write_str("false")?,
        Formula::Pred { name } => out.write_str(name)?,
        Formula::Not { arg } => {
            out.write_str("!")?;
            write_formula(arg, 3, out)?;
        }
        Formula::Eventually { interval, arg } => {
            write!(out, "F[{},{}] ", interval.a(), interval.b())?;
            write_formula(arg, 3, out)?;
        }
        Formula::Always { interval, arg } => {
            write!(out, "G[{},{}] ", interval.a(), interval.b())?;
            write_formula(arg, 3, out)?;
        }
        Formula::Until {
            interval,
            left,
            right,
        } => {
            write_formula(left, 3, out)?;
            write!(out, " U[{},{}] ", interval.a(), interval.b())?;
            write_formula(right, 3, out)?;
        }
        Formula::And { args } | Formula::Or { args } => {
            let is_and = matches!(f, Formula::And { .. });
            let (sep, child_prec) = if is_and { (" & ", 2) } else { (" | ", 1) };
            // Fewer than two arguments is not valid (see `Formula::validate`); print
            // the equivalent formula rather than text that does not parse.
            match args.as_slice() {
                [] => out.write_str(if is_and { "true" } else { "false" })?,
                [only] => write_formula(only, child_prec, out)?,
                _ => {}
            }
            for (i, arg) in args.iter().enumerate().filter(|_| args.len() >= 2) {
                if i > 0 {
                    out.write_str(sep)?;
                }
                write_formula(arg, child_prec, out)?;
            }
        }
    }
    if parens {
        out.write_str(")")?;
    }
    Ok(())
}

/// Canonical text: minimal parentheses, single spaces around binary operators.
impl fmt::Display for Formula {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_formula(self, 0, out)
    }
}
