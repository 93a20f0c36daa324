//! Keys: the console's own key type (independent of crossterm, so scripts and tests can
//! make them) and the conversions from crossterm events and from script words. What a
//! key does is each panel's own table (`component::Binding`).

use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// A key the console reacts to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    Char(char),
    Tab,
    BackTab,
    Enter,
    Esc,
    Up,
    Down,
    Left,
    Right,
    PageUp,
    PageDown,
    Home,
    End,
    /// Ctrl-C: in raw mode it arrives as a key, and it means quit.
    CtrlC,
}

/// A crossterm key event as a console key (presses and repeats only).
pub fn from_crossterm(ev: KeyEvent) -> Option<Key> {
    if ev.kind == KeyEventKind::Release {
        return None;
    }
    if ev.modifiers.contains(KeyModifiers::CONTROL) {
        return matches!(ev.code, KeyCode::Char('c') | KeyCode::Char('C')).then_some(Key::CtrlC);
    }
    Some(match ev.code {
        KeyCode::Char(c) => Key::Char(c),
        KeyCode::Tab => Key::Tab,
        KeyCode::BackTab => Key::BackTab,
        KeyCode::Enter => Key::Enter,
        KeyCode::Esc => Key::Esc,
        KeyCode::Up => Key::Up,
        KeyCode::Down => Key::Down,
        KeyCode::Left => Key::Left,
        KeyCode::Right => Key::Right,
        KeyCode::PageUp => Key::PageUp,
        KeyCode::PageDown => Key::PageDown,
        KeyCode::Home => Key::Home,
        KeyCode::End => Key::End,
        _ => return None,
    })
}

/// A script word as a key: `space`, `tab`, `shift-tab`, `enter`, `esc`, `up`, `down`,
/// `left`, `right`, `pageup`, `pagedown`, `home`, `end`, `ctrl-c`, or any single character.
pub fn from_word(word: &str) -> Option<Key> {
    Some(match word {
        "space" => Key::Char(' '),
        "tab" => Key::Tab,
        "shift-tab" | "backtab" => Key::BackTab,
        "enter" => Key::Enter,
        "esc" => Key::Esc,
        "up" => Key::Up,
        "down" => Key::Down,
        "left" => Key::Left,
        "right" => Key::Right,
        "pageup" => Key::PageUp,
        "pagedown" => Key::PageDown,
        "home" => Key::Home,
        "end" => Key::End,
        "ctrl-c" => Key::CtrlC,
        w => {
            let mut cs = w.chars();
            match (cs.next(), cs.next()) {
                (Some(c), None) => Key::Char(c),
                _ => return None,
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ctrl_c_is_quit_and_words_parse() {
        let ev = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(from_crossterm(ev), Some(Key::CtrlC));
        assert_eq!(from_word("space"), Some(Key::Char(' ')));
        assert_eq!(from_word("+"), Some(Key::Char('+')));
        assert_eq!(from_word("spacex"), None);
    }
}
