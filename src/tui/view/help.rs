//! The help overlay: every key of the screen shown, under the panel that answers it, from
//! the same tables the keys are dispatched by (so the help cannot forget a key). In two
//! columns when one does not fit the height, each text wrapped to its column.

use crate::tui::component::Help;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Paragraph, Widget};

/// The key labels' column.
const LABEL: usize = 11;
const FOOTER: &str = "scripts: amrlab tui EXP --script FILE --screen-dump OUT";

/// `text` in lines of at most `width` characters, broken between words.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let last = lines.last_mut().expect("one line");
        let n = last.chars().count();
        if n > 0 && n + 1 + word.chars().count() > width {
            lines.push(word.to_string());
        } else {
            if n > 0 {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
}

/// One section's lines in a column `width` wide: its heading, then each key with its
/// text wrapped beside the label.
fn section(name: &str, keys: &[Help], width: usize) -> Vec<Line<'static>> {
    let mut lines = vec![Line::styled(
        name.to_string(),
        Style::new().add_modifier(Modifier::UNDERLINED),
    )];
    for h in keys.iter().filter(|h| !h.label.is_empty()) {
        let text = wrap(h.text, width.saturating_sub(LABEL).max(8));
        for (i, t) in text.into_iter().enumerate() {
            let label = if i == 0 { h.label } else { "" };
            lines.push(Line::from(vec![
                Span::styled(
                    format!(" {label:<w$}", w = LABEL - 1),
                    Style::new().add_modifier(Modifier::BOLD),
                ),
                Span::raw(t),
            ]));
        }
    }
    lines
}

/// Sections one after another, a blank line between.
fn column(blocks: &[Vec<Line<'static>>]) -> Vec<Line<'static>> {
    let mut out = Vec::new();
    for b in blocks {
        if !out.is_empty() {
            out.push(Line::from(""));
        }
        out.extend(b.iter().cloned());
    }
    out
}

/// The lines of one column, or of two (whole sections each, the left one holding about
/// half), wrapped to the width they get.
fn layout(
    sections: &[(&'static str, Vec<Help>)],
    area: Rect,
) -> (Vec<Line<'static>>, Vec<Line<'static>>) {
    let inner_w = usize::from(area.width.saturating_sub(4));
    let room = usize::from(area.height.saturating_sub(4));
    let natural = sections
        .iter()
        .flat_map(|(_, keys)| keys.iter().map(|h| LABEL + h.text.chars().count()))
        .max()
        .unwrap_or(0);
    let one_w = natural.min(inner_w);
    let blocks: Vec<_> = sections.iter().map(|(n, k)| section(n, k, one_w)).collect();
    let one = column(&blocks);
    if one.len() <= room {
        return (one, Vec::new());
    }
    let half_w = inner_w.saturating_sub(2) / 2;
    let blocks: Vec<_> = sections
        .iter()
        .map(|(n, k)| section(n, k, half_w))
        .collect();
    let total: usize = blocks.iter().map(|b| b.len() + 1).sum();
    let mut acc = 0;
    let split = blocks
        .iter()
        .position(|b| {
            acc += b.len() + 1;
            acc * 2 >= total
        })
        .map_or(blocks.len(), |i| i + 1);
    (column(&blocks[..split]), column(&blocks[split..]))
}

pub fn render(sections: &[(&'static str, Vec<Help>)], area: Rect, buf: &mut Buffer) {
    let (left, right) = layout(sections, area);
    let width = |ls: &[Line]| ls.iter().map(Line::width).max().unwrap_or(0) as u16;
    let (lw, rw) = (width(&left), width(&right));
    let body_w = if right.is_empty() { lw } else { lw + 2 + rw };
    let inner_w = body_w.max(FOOTER.len() as u16);
    let inner_h = left.len().max(right.len()) as u16 + 2;
    let popup = area.centered(
        Constraint::Length((inner_w + 2).min(area.width)),
        Constraint::Length((inner_h + 2).min(area.height)),
    );
    Clear.render(popup, buf);
    let block = Block::bordered().title(" keys (any key closes) ");
    let inner = block.inner(popup);
    block.render(popup, buf);
    let [body, _, foot] = inner.layout(&Layout::vertical([
        Constraint::Fill(1),
        Constraint::Length(1),
        Constraint::Length(1),
    ]));
    let [l, r] = body.layout(&Layout::horizontal([
        Constraint::Length(lw + 2),
        Constraint::Fill(1),
    ]));
    Paragraph::new(left).render(l, buf);
    Paragraph::new(right).render(r, buf);
    Paragraph::new(FOOTER).render(foot, buf);
}

#[cfg(test)]
mod tests {
    use super::wrap;

    #[test]
    fn texts_wrap_between_words() {
        assert_eq!(wrap("one two three", 7), vec!["one two", "three"]);
        assert_eq!(wrap("unbreakable", 4), vec!["unbreakable"]);
        assert_eq!(wrap("a b", 80), vec!["a b"]);
    }
}
