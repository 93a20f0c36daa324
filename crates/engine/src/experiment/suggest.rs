//! Errors a user can act on: "did you mean" for a misspelt key or kind, and the type a
//! value should have in words rather than Rust's names (`expected u32`).

/// The candidate closest to `word`, if it is close enough to be what was meant: a few
/// edits away, for its length (Levenshtein distance at most 1 for short words, a third of
/// the length for long ones) or sharing a long prefix (Jaro-Winkler 0.9).
pub fn closest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let allowed = (word.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .map(|c| {
            (
                strsim::levenshtein(word, c),
                strsim::jaro_winkler(word, c),
                c,
            )
        })
        .filter(|&(d, jw, _)| d <= allowed || jw >= 0.9)
        .min_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)))
        .map(|(_, _, c)| c)
}

/// An unknown kind (`what`: "planner", "controller") named with the closest of `known`
/// when one is close enough, and the list of the kinds.
pub fn unknown_kind(what: &str, word: &str, known: &[&str]) -> String {
    let list = known.join(", ");
    match closest(word, known.iter().copied()) {
        Some(k) => {
            format!("unknown {what} kind `{word}`; did you mean `{k}`? The kinds are {list}")
        }
        None => format!("unknown {what} kind `{word}`; expected one of {list}"),
    }
}

/// The words in backticks of `text`, in order.
fn quoted(text: &str) -> Vec<&str> {
    text.split('`').skip(1).step_by(2).collect()
}

/// serde's `unknown field `x`, expected one of `a`, `b`` (or `unknown variant`) with the
/// closest name offered first; other messages are reworded for the types they expect.
pub fn reword(message: &str) -> String {
    for what in ["unknown field", "unknown variant"] {
        let Some(rest) = message.strip_prefix(what) else {
            continue;
        };
        let words = quoted(rest);
        let Some((word, known)) = words.split_first() else {
            break;
        };
        if let Some(best) = closest(word, known.iter().copied()) {
            return format!("{what} `{word}`; did you mean `{best}`?");
        }
        break;
    }
    types_in_words(message)
}

/// `invalid type: string "ten", expected u32` as `expected a whole number (0 or more),
/// found the string "ten"`.
fn types_in_words(message: &str) -> String {
    let Some((found, expected)) = message
        .strip_prefix("invalid type: ")
        .and_then(|m| m.split_once(", expected "))
    else {
        return message.to_string();
    };
    let words = match expected.trim() {
        "u8" | "u16" | "u32" | "u64" | "usize" => "a whole number (0 or more)",
        "i8" | "i16" | "i32" | "i64" | "isize" => "a whole number",
        "f32" | "f64" => "a number (like 0.5)",
        "a boolean" | "bool" => "true or false",
        "a string" | "string" => "a text in quotes",
        "a sequence" => "a list in brackets, like [1, 2]",
        other => other,
    };
    format!("expected {words}, found {found}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_misspelt_name_is_offered_its_closest_and_types_read_as_words() {
        assert_eq!(
            reword("unknown field `alpah`, expected one of `alpha`, `gamma`, `epsilon`"),
            "unknown field `alpah`; did you mean `alpha`?"
        );
        let far = "unknown field `zzz`, expected one of `alpha`, `gamma`";
        assert_eq!(reword(far), far, "nothing close: the list stays");
        assert_eq!(
            reword("unknown variant `astr`, expected one of `ql`, `astar`"),
            "unknown variant `astr`; did you mean `astar`?"
        );
        assert_eq!(
            reword("invalid type: string \"ten\", expected u32"),
            "expected a whole number (0 or more), found string \"ten\""
        );
        assert_eq!(closest("dmmtq", ["ql", "dmmtql", "doql"]), Some("dmmtql"));
        assert_eq!(closest("x", ["ql", "astar"]), None);
        assert_eq!(
            unknown_kind("controller", "dwb", &["cone", "dwa"]),
            "unknown controller kind `dwb`; did you mean `dwa`? The kinds are cone, dwa"
        );
        assert_eq!(
            unknown_kind("planner", "rrt", &["ql", "astar"]),
            "unknown planner kind `rrt`; expected one of ql, astar"
        );
    }
}
