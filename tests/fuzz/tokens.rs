//! Value tokens of the case-file properties: replacement TOML values classified by type, the
//! type each case key expects, whether a token is certain to be rejected at a key, and the
//! formatting of numbers and pairs as TOML.

/// What a replacement value token is, as TOML.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tok {
    /// A non-negative integer that fits in usize.
    Count,
    /// Any other finite number.
    Number,
    /// nan or inf.
    NonFinite,
    /// An array of two finite numbers.
    Pair,
    /// An array of two numbers, not both finite.
    PairNonFinite,
    /// A blank string.
    Blank,
    /// A string with text in it.
    Str,
    Bool,
    /// A well-formed value of another type: wrong-length or mixed arrays, tables, dates.
    Other,
    /// Not a well-formed value (the error may be reported at a later line), or one whose
    /// reading depends on the parser.
    Syntax,
}

pub const TOKENS: &[(&str, Tok)] = &[
    ("0", Tok::Count),
    ("1", Tok::Count),
    ("7", Tok::Count),
    ("1_000", Tok::Count),
    ("0x1F", Tok::Count),
    ("0o17", Tok::Count),
    ("0b1000", Tok::Count),
    ("9223372036854775807", Tok::Count),
    ("-1", Tok::Number),
    ("-9223372036854775808", Tok::Number),
    ("0.0", Tok::Number),
    ("-0.0", Tok::Number),
    ("2.5", Tok::Number),
    ("-3.5e-7", Tok::Number),
    ("+12.0", Tok::Number),
    ("1e308", Tok::Number),
    ("-1e308", Tok::Number),
    ("1.7976931348623157e308", Tok::Number),
    ("5e-324", Tok::Number),
    ("1e-310", Tok::Number),
    ("1e-300", Tok::Number),
    ("nan", Tok::NonFinite),
    ("+nan", Tok::NonFinite),
    ("-nan", Tok::NonFinite),
    ("inf", Tok::NonFinite),
    ("+inf", Tok::NonFinite),
    ("-inf", Tok::NonFinite),
    ("[0, 1]", Tok::Pair),
    ("[0.25, -3]", Tok::Pair),
    ("[ 1 , 2 , ]", Tok::Pair),
    ("[-1e308, 1e308]", Tok::Pair),
    ("[1e308, 1.7976931348623157e308]", Tok::Pair),
    ("[0.0, 5e-324]", Tok::Pair),
    ("[5e-324, 1e-300]", Tok::Pair),
    ("[1e300, 1e300]", Tok::Pair),
    ("[nan, 0]", Tok::PairNonFinite),
    ("[0, inf]", Tok::PairNonFinite),
    ("[-inf, nan]", Tok::PairNonFinite),
    ("[]", Tok::Other),
    ("[1.0]", Tok::Other),
    ("[1, 2, 3]", Tok::Other),
    ("[[1, 2]]", Tok::Other),
    ("[1, \"a\"]", Tok::Other),
    ("[\"a\", \"b\"]", Tok::Other),
    ("[true, false]", Tok::Other),
    ("{}", Tok::Other),
    ("{ a = 1 }", Tok::Other),
    ("{ center = [0, 0] }", Tok::Other),
    ("1979-05-27", Tok::Other),
    ("1979-05-27T07:32:00Z", Tok::Other),
    ("07:32:00", Tok::Other),
    ("\"abc\"", Tok::Str),
    ("'literal'", Tok::Str),
    ("\"1.0\"", Tok::Str),
    ("\"circle\"", Tok::Str),
    ("\"rectangle\"", Tok::Str),
    ("\"uniform\"", Tok::Str),
    ("\"rotating\"", Tok::Str),
    ("\"wire\"", Tok::Str),
    ("\"regular\"", Tok::Str),
    ("\"fitted\"", Tok::Str),
    ("\"Circle\"", Tok::Str),
    ("\"-ksp_type cg -ksp_rtol -1e-3\"", Tok::Str),
    ("\"caf\\u00e9 \\\"q\\\"\"", Tok::Str),
    ("\"a\\u0000b\"", Tok::Str),
    ("\"\"\"multi\nline\"\"\"", Tok::Str),
    ("\"\"", Tok::Blank),
    ("\"   \"", Tok::Blank),
    ("''", Tok::Blank),
    ("\"\\t\\n\"", Tok::Blank),
    ("true", Tok::Bool),
    ("false", Tok::Bool),
    ("1e999", Tok::Syntax),
    ("18446744073709551616", Tok::Syntax),
    ("NaN", Tok::Syntax),
    ("Infinity", Tok::Syntax),
    ("--1", Tok::Syntax),
    ("1.", Tok::Syntax),
    (".5", Tok::Syntax),
    ("1e", Tok::Syntax),
    ("0x", Tok::Syntax),
    ("01", Tok::Syntax),
    ("1 2", Tok::Syntax),
    ("[1 2]", Tok::Syntax),
    ("[1,", Tok::Syntax),
    ("\"unterminated", Tok::Syntax),
    ("'", Tok::Syntax),
    ("", Tok::Syntax),
    ("= 1", Tok::Syntax),
    ("abc", Tok::Syntax),
    (
        "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",
        Tok::Syntax,
    ),
    (
        "{ a = { b = { c = { d = { e = { f = 1 } } } } } }",
        Tok::Other,
    ),
];

/// The type a case key expects.
#[derive(Debug, Clone, Copy)]
pub enum Ty {
    Float,
    Pair,
    Count,
    /// `field.b0` of a rotating field: a number.
    B0Scalar,
    /// `field.b0` of a uniform field: a pair.
    B0Vector,
    /// `output.dir`: a non-blank string.
    Dir,
    /// A PETSc option string: any string.
    Options,
    Bool,
    /// `field.corners`: two pairs; no token is one.
    Corners,
    Kind(&'static [&'static str]),
}

/// Whether `tok` is certain to be rejected at the key it replaces (`Some(true)`), certain
/// to be read there (`Some(false)`; it may still be invalid elsewhere), or neither (`None`).
pub fn rejected_at_key(ty: Ty, tok: &str, class: Tok) -> Option<bool> {
    use Tok::*;
    let number = matches!(class, Count | Number);
    Some(match (ty, class) {
        (_, Syntax) => return None,
        (Ty::Float | Ty::B0Scalar, _) => !number,
        (Ty::Pair | Ty::B0Vector, _) => class != Pair,
        (Ty::Count, _) => class != Count,
        (Ty::Dir, _) => class != Str,
        (Ty::Options, _) => !matches!(class, Str | Blank),
        (Ty::Bool, _) => class != Bool,
        (Ty::Corners, _) => true,
        (Ty::Kind(names), _) => !names.iter().any(|n| tok == format!("\"{n}\"")),
    })
}

/// Format `v` as a TOML float.
pub fn num(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v:?}")
    }
}

pub fn pair(v: [f64; 2]) -> String {
    format!("[{}, {}]", num(v[0]), num(v[1]))
}

/// Parse a value written by [`num`] / [`pair`] back (`None` once a hostile token replaced it).
pub fn parse_pair(s: &str) -> Option<[f64; 2]> {
    let (a, b) = s.strip_prefix('[')?.strip_suffix(']')?.split_once(',')?;
    Some([a.trim().parse().ok()?, b.trim().parse().ok()?])
}
