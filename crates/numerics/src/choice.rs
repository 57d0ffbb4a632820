//! Choices among a fixed set of names (a solver, a limit mode, the units of a table): one
//! spelling for the command line, the files and Python, and one parse with one error.

/// A value chosen by name from a fixed list.
pub trait Choice: Sized + Copy + PartialEq + 'static {
    /// Every choice, in the order they are listed.
    const ALL: &'static [Self];

    /// The name as command lines, files and Python spell it.
    fn name(self) -> &'static str;

    /// The choice named `name`, or an error listing the names.
    fn from_name(name: &str) -> Result<Self, UnknownChoice> {
        Self::ALL.iter().copied().find(|choice| choice.name() == name).ok_or_else(|| UnknownChoice {
            name: name.to_string(),
            expected: Self::ALL.iter().map(|choice| choice.name()).collect(),
        })
    }

    /// The names, comma-separated (`sampled, continuous`).
    fn names() -> String {
        Self::ALL.iter().map(|choice| choice.name()).collect::<Vec<_>>().join(", ")
    }
}

/// A name that is none of a [`Choice`]'s.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("must be one of {} (got {})", expected.join(", "), quoted(name))]
pub struct UnknownChoice {
    /// The name given.
    pub name: String,
    /// The names there are.
    pub expected: Vec<&'static str>,
}

/// Longer names are cut to this many characters in the message.
const MAX_QUOTED_CHARS: usize = 60;

/// `name` in quotes, cut to [`MAX_QUOTED_CHARS`] characters.
fn quoted(name: &str) -> String {
    if name.chars().count() <= MAX_QUOTED_CHARS {
        format!("{name:?}")
    } else {
        let head: String = name.chars().take(MAX_QUOTED_CHARS).collect();
        format!("{head:?}… ({} bytes)", name.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Side {
        Left,
        Right,
    }

    impl Choice for Side {
        const ALL: &'static [Self] = &[Self::Left, Self::Right];
        fn name(self) -> &'static str {
            match self {
                Self::Left => "left",
                Self::Right => "right",
            }
        }
    }

    #[test]
    fn names_parse_back_and_others_are_refused_with_the_list() {
        for side in Side::ALL {
            assert_eq!(Side::from_name(side.name()), Ok(*side));
        }
        assert_eq!(Side::names(), "left, right");
        assert_eq!(Side::from_name("up").unwrap_err().to_string(), r#"must be one of left, right (got "up")"#);
        let long = "x".repeat(1000);
        assert!(Side::from_name(&long).unwrap_err().to_string().len() < 200, "a long name is shortened");
    }
}
