//! Mutations of the shipped cases (`cases/*.toml`): text edits (lines deleted, duplicated or
//! swapped, values replaced, text inserted or truncated) with the key they must be rejected
//! at, and raw byte edits (invalid UTF-8, cuts inside a multi-byte character).
use std::path::{Path, PathBuf};

use crate::tokens::{rejected_at_key, Ty, TOKENS};
use proptest::prelude::*;

/// `cases/*.toml`, sorted by name.
pub fn shipped() -> Vec<(PathBuf, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("cases/")
        .map(|e| e.expect("cases/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 10, "expected the shipped cases in {dir:?}");
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("read a shipped case");
            (p, text)
        })
        .collect()
}

#[derive(Debug, Clone)]
pub enum TextEdit {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    ReplaceValue { line: usize, token: usize },
    Truncate(usize),
    Insert { at: usize, text: String },
}

pub fn text_edit() -> impl Strategy<Value = TextEdit> {
    let i = || 0usize..100_000;
    let special = prop::sample::select(vec![
        '[', ']', '=', '"', '\'', '#', '.', ',', '\n', '\r', '\t', ' ', '-', '{', '}', 'x', '1',
        '\u{0}', '\u{7f}', '\u{e9}', '\u{2014}', '\u{feff}',
    ]);
    let chars = prop_oneof![3 => special, 1 => any::<char>()];
    let text = prop::collection::vec(chars, 1..8).prop_map(|v| v.into_iter().collect());
    prop_oneof![
        2 => i().prop_map(TextEdit::DeleteLine),
        2 => i().prop_map(TextEdit::DuplicateLine),
        1 => (i(), i()).prop_map(|(a, b)| TextEdit::SwapLines(a, b)),
        4 => (i(), 0..TOKENS.len()).prop_map(|(line, token)| TextEdit::ReplaceValue { line, token }),
        1 => i().prop_map(TextEdit::Truncate),
        3 => (i(), text).prop_map(|(at, text)| TextEdit::Insert { at, text }),
    ]
}

/// The dotted key of `key = value` line `k` of `lines`, tracking the headers above it.
pub fn dotted_key(lines: &[&str], k: usize) -> Option<String> {
    let mut table = String::new();
    let mut counts = std::collections::HashMap::<String, usize>::new();
    for l in &lines[..k] {
        let t = l.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|t| t.strip_suffix("]]")) {
            let i = counts.entry(name.to_string()).or_insert(0);
            table = format!("{name}[{i}]");
            *i += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|t| t.strip_suffix(']')) {
            table = name.to_string();
        }
    }
    let key = lines[k].split_once('=')?.0.trim();
    Some(format!("{table}.{key}"))
}

/// The type of a key of the shipped cases, where it does not depend on the file.
pub fn shipped_ty(dotted: &str) -> Option<Ty> {
    let key = dotted.rsplit('.').next()?;
    Some(match key {
        "x" | "y" | "center" | "position" | "force" | "magnetization" => Ty::Pair,
        "n" | "nx" | "ny" | "every" | "collocation_points" | "cut_subdivisions" => Ty::Count,
        "radius"
        | "viscosity"
        | "permeability"
        | "omega"
        | "mason"
        | "current"
        | "mu_r"
        | "dt"
        | "t_end"
        | "torque"
        | "collocation_density"
        | "chi0"
        | "ms"
        | "amplitude"
        | "frequency"
        | "phase" => Ty::Float,
        "dir" => Ty::Dir,
        "images" => Ty::Bool,
        _ => return None,
    })
}

/// Apply `e`; `Some(key)` if the edit is certain to be rejected at that key.
pub fn apply_text(text: &mut String, e: &TextEdit) -> Option<String> {
    let boundary = |text: &str, at: usize| {
        let mut at = at % (text.len() + 1);
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        at
    };
    match e {
        TextEdit::Truncate(at) => {
            text.truncate(boundary(text, *at));
            return None;
        }
        TextEdit::Insert { at, text: ins } => {
            text.insert_str(boundary(text, *at), ins);
            return None;
        }
        _ => {}
    }
    let mut lines: Vec<&str> = text.split_inclusive('\n').collect();
    let n = lines.len().max(1);
    let mut expect = None;
    let owned;
    match e {
        TextEdit::DeleteLine(k) => {
            if !lines.is_empty() {
                lines.remove(k % n);
            }
        }
        TextEdit::DuplicateLine(k) => {
            if let Some(&l) = lines.get(k % n) {
                lines.insert(k % n, l);
            }
        }
        TextEdit::SwapLines(a, b) => {
            if !lines.is_empty() {
                lines.swap(a % n, b % n);
            }
        }
        TextEdit::ReplaceValue { line, token } => {
            let candidates: Vec<usize> = (0..lines.len())
                .filter(|&k| !lines[k].trim_start().starts_with('#') && lines[k].contains('='))
                .collect();
            if let Some(&k) = candidates.get(line % candidates.len().max(1)) {
                let (tok, class) = TOKENS[*token];
                let key = dotted_key(&lines, k);
                let lhs = lines[k].split_once('=').map_or("", |(lhs, _)| lhs);
                owned = format!("{lhs}= {tok}\n");
                let ty = key.as_deref().and_then(shipped_ty);
                if let (Some(key), Some(ty)) = (key, ty) {
                    expect = rejected_at_key(ty, tok, class)
                        .unwrap_or(false)
                        .then_some(key);
                }
                lines[k] = &owned;
            }
        }
        TextEdit::Truncate(_) | TextEdit::Insert { .. } => {}
    }
    *text = lines.concat();
    expect
}

#[derive(Debug, Clone)]
pub enum ByteEdit {
    Insert { at: usize, bytes: Vec<u8> },
    Truncate(usize),
    Xor { at: usize, mask: u8 },
}

pub fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    let i = || 0usize..100_000;
    let invalid: Vec<Vec<u8>> = vec![
        vec![0xff],
        vec![0xc3],
        vec![0xe2, 0x80],
        vec![0xed, 0xa0, 0x80],
        vec![0xf4, 0x90, 0x80, 0x80],
        vec![0xc0, 0xaf],
        vec![0xef, 0xbb, 0xbf],
        vec![0x00],
        vec![b'\r'],
    ];
    let bytes = prop_oneof![
        prop::sample::select(invalid),
        prop::collection::vec(any::<u8>(), 1..6),
    ];
    prop_oneof![
        3 => (i(), bytes).prop_map(|(at, bytes)| ByteEdit::Insert { at, bytes }),
        2 => i().prop_map(ByteEdit::Truncate),
        1 => (i(), 1u8..=255).prop_map(|(at, mask)| ByteEdit::Xor { at, mask }),
    ]
}

pub fn apply_bytes(bytes: &mut Vec<u8>, e: &ByteEdit) {
    match e {
        ByteEdit::Insert { at, bytes: ins } => {
            let at = at % (bytes.len() + 1);
            bytes.splice(at..at, ins.iter().copied());
        }
        ByteEdit::Truncate(at) => bytes.truncate(at % (bytes.len() + 1)),
        ByteEdit::Xor { at, mask } => {
            if !bytes.is_empty() {
                let k = at % bytes.len();
                bytes[k] ^= mask;
            }
        }
    }
}

/// Truncation points inside the multi-byte characters of the shipped cases, where `Truncate`
/// leaves invalid UTF-8 behind.
pub fn split_chars(text: &str) -> impl Iterator<Item = usize> + '_ {
    text.char_indices()
        .filter(|(_, c)| c.len_utf8() > 1)
        .map(|(i, _)| i + 1)
}
