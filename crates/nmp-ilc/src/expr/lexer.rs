//! Tokens of the expression language, with 1-based character columns.

use super::error::Fail;

/// What a token is.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Tok {
    /// A finite number literal.
    Num(f64),
    /// A name: `[A-Za-z_][A-Za-z0-9_]*`.
    Ident(String),
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    LParen,
    RParen,
    Comma,
    /// After the last character.
    End,
}

/// A token and the 1-based column of its first character.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Token {
    pub(super) tok: Tok,
    pub(super) col: usize,
}

impl Tok {
    /// How the token is named in messages.
    pub(super) fn describe(&self) -> String {
        match self {
            Tok::Num(x) => format!("number {x}"),
            Tok::Ident(name) => format!("name \"{name}\""),
            Tok::Plus => "'+'".into(),
            Tok::Minus => "'-'".into(),
            Tok::Star => "'*'".into(),
            Tok::Slash => "'/'".into(),
            Tok::Caret => "'^'".into(),
            Tok::LParen => "'('".into(),
            Tok::RParen => "')'".into(),
            Tok::Comma => "','".into(),
            Tok::End => "the end of the input".into(),
        }
    }
}

fn is_name_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Whether `name` is a valid name of the language.
pub(super) fn is_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(is_name_start) && chars.all(is_name_char)
}

/// Splits `chars` into tokens; the last one is [`Tok::End`].
pub(super) fn tokenize(chars: &[char]) -> Result<Vec<Token>, Fail> {
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let col = i + 1;
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let single = match c {
            '+' => Some(Tok::Plus),
            '-' => Some(Tok::Minus),
            '*' => Some(Tok::Star),
            '/' => Some(Tok::Slash),
            '^' => Some(Tok::Caret),
            '(' => Some(Tok::LParen),
            ')' => Some(Tok::RParen),
            ',' => Some(Tok::Comma),
            _ => None,
        };
        if let Some(tok) = single {
            tokens.push(Token { tok, col });
            i += 1;
        } else if is_name_start(c) {
            let start = i;
            while i < chars.len() && is_name_char(chars[i]) {
                i += 1;
            }
            tokens.push(Token { tok: Tok::Ident(chars[start..i].iter().collect()), col });
        } else if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit)) {
            let start = i;
            let digits = |i: &mut usize| {
                while *i < chars.len() && chars[*i].is_ascii_digit() {
                    *i += 1;
                }
            };
            digits(&mut i);
            if chars.get(i) == Some(&'.') {
                i += 1;
                digits(&mut i);
            }
            if matches!(chars.get(i), Some('e' | 'E')) {
                let sign = usize::from(matches!(chars.get(i + 1), Some('+' | '-')));
                if chars.get(i + 1 + sign).is_some_and(char::is_ascii_digit) {
                    i += 1 + sign;
                    digits(&mut i);
                }
            }
            if chars.get(i).is_some_and(|&c| is_name_char(c) || c == '.') {
                let mut end = i;
                while end < chars.len() && (is_name_char(chars[end]) || chars[end] == '.') {
                    end += 1;
                }
                let text: String = chars[start..end].iter().collect();
                return Err(Fail::at(format!("malformed number \"{text}\""), col));
            }
            let text: String = chars[start..i].iter().collect();
            match text.parse::<f64>() {
                Ok(x) if x.is_finite() => tokens.push(Token { tok: Tok::Num(x), col }),
                Ok(_) => return Err(Fail::at(format!("number \"{text}\" is out of range"), col)),
                Err(_) => return Err(Fail::at(format!("malformed number \"{text}\""), col)),
            }
        } else {
            return Err(Fail::at(format!("unexpected character {c:?}"), col));
        }
    }
    tokens.push(Token { tok: Tok::End, col: chars.len() + 1 });
    Ok(tokens)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(s: &str) -> Vec<Tok> {
        let chars: Vec<char> = s.chars().collect();
        tokenize(&chars).map(|t| t.into_iter().map(|t| t.tok).collect()).unwrap_or_default()
    }

    fn fail(s: &str) -> Fail {
        let chars: Vec<char> = s.chars().collect();
        match tokenize(&chars) {
            Err(f) => f,
            Ok(t) => Fail::at(format!("accepted: {t:?}"), 0),
        }
    }

    #[test]
    fn numbers() {
        assert_eq!(
            toks("1 2.5 1e-3 .5 1E+2 3. 7e2"),
            vec![
                Tok::Num(1.0),
                Tok::Num(2.5),
                Tok::Num(1e-3),
                Tok::Num(0.5),
                Tok::Num(100.0),
                Tok::Num(3.0),
                Tok::Num(700.0),
                Tok::End
            ]
        );
    }

    #[test]
    fn names_operators_and_columns() {
        let chars: Vec<char> = "a_1+ (b)^-2,".chars().collect();
        let t = tokenize(&chars).unwrap_or_default();
        let cols: Vec<usize> = t.iter().map(|t| t.col).collect();
        assert_eq!(cols, vec![1, 4, 6, 7, 8, 9, 10, 11, 12, 13]);
        assert_eq!(t[0].tok, Tok::Ident("a_1".into()));
        assert!(is_name("_x9"));
        assert!(!is_name("9x"));
        assert!(!is_name(""));
        assert!(!is_name("a b"));
    }

    #[test]
    fn lexical_errors() {
        let f = fail("x # 2");
        assert_eq!(f.position, Some(3));
        assert!(f.message.contains("unexpected character '#'"), "{}", f.message);
        let f = fail("1 + 2x");
        assert_eq!(f.position, Some(5));
        assert!(f.message.contains("malformed number \"2x\""), "{}", f.message);
        assert!(fail("1.2.3").message.contains("malformed"));
        assert!(fail("2e").message.contains("malformed"));
        assert!(fail("1e999").message.contains("out of range"));
        assert_eq!(fail("é + .").position, Some(1));
        assert_eq!(fail("1 + .").position, Some(5));
    }
}
