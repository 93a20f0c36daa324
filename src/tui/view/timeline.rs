//! The replay's status bar: playing or paused, the tick and time shown against the end,
//! a progress bar; and the playback keys (play, step, jump, speed).

use crate::tui::component::{Binding, Component, Help, Reply, find, help_of};
use crate::tui::input::Key;
use crate::tui::replay::{ReplayView, playback_label};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Widget;

#[derive(Clone, Copy)]
enum Act {
    Play,
    Step(i64),
    Jump(f64),
    End(bool),
    Speed(bool),
}

const KEYS: &[Binding<Act>] = &[
    Binding {
        keys: &[Key::Char(' ')],
        label: "space",
        help: "play / pause",
        action: Act::Play,
    },
    Binding {
        keys: &[Key::Char('n'), Key::Char('.')],
        label: "n . N ,",
        help: "next / previous tick",
        action: Act::Step(1),
    },
    Binding {
        keys: &[Key::Char('N'), Key::Char(',')],
        label: "",
        help: "",
        action: Act::Step(-1),
    },
    Binding {
        keys: &[Key::Char(']')],
        label: "] [",
        help: "1 s on / back",
        action: Act::Jump(1.0),
    },
    Binding {
        keys: &[Key::Char('[')],
        label: "",
        help: "",
        action: Act::Jump(-1.0),
    },
    Binding {
        keys: &[Key::Char('}')],
        label: "} {",
        help: "10 s on / back",
        action: Act::Jump(10.0),
    },
    Binding {
        keys: &[Key::Char('{')],
        label: "",
        help: "",
        action: Act::Jump(-10.0),
    },
    Binding {
        keys: &[Key::Home, Key::Char('g')],
        label: "g G",
        help: "first / last tick (home end)",
        action: Act::End(false),
    },
    Binding {
        keys: &[Key::End, Key::Char('G')],
        label: "",
        help: "",
        action: Act::End(true),
    },
    Binding {
        keys: &[Key::Char('+'), Key::Char('=')],
        label: "+= -_",
        help: "faster / slower (to 16x)",
        action: Act::Speed(true),
    },
    Binding {
        keys: &[Key::Char('-'), Key::Char('_')],
        label: "",
        help: "",
        action: Act::Speed(false),
    },
];

pub struct Timeline;

impl Component<ReplayView> for Timeline {
    fn name(&self) -> &'static str {
        "playback"
    }

    fn help(&self) -> Vec<Help> {
        help_of(KEYS)
    }

    fn on_key(&mut self, key: Key, v: &mut ReplayView) -> Reply {
        let Some(act) = find(KEYS, key) else {
            return Reply::Ignored;
        };
        match act {
            Act::Play => v.play_pause(),
            Act::Step(n) => v.step(n),
            Act::Jump(s) => v.jump_s(s),
            Act::End(end) => v.to_end(end),
            Act::Speed(faster) => v.set_speed(faster),
        }
        Reply::Handled
    }

    fn render(&self, v: &ReplayView, area: Rect, buf: &mut Buffer) {
        let state = if v.playing {
            Span::styled(" ▶ playing ", Style::new().fg(Color::Black).bg(Color::Cyan))
        } else {
            Span::styled(
                " ‖ paused ",
                Style::new().fg(Color::Black).bg(Color::Yellow),
            )
        };
        let last = v.last_tick();
        let bar = {
            const W: usize = 20;
            let done = (v.tick * W).checked_div(last).unwrap_or(W);
            format!("{}{}", "█".repeat(done), "░".repeat(W - done))
        };
        let parts = vec![
            format!("tick {}/{last}", v.tick),
            format!("t {:.2}/{:.2} s", v.time_s(), v.end_s()),
            bar,
            format!("{} real time", playback_label(v.speed)),
            format!("seed {}", v.seed),
            "? help".into(),
            format!("replay of {}", v.dir),
        ];
        let room = usize::from(area.width).saturating_sub(state.width() + 1);
        Line::from(vec![
            state,
            Span::raw(" "),
            Span::raw(super::fit_parts(&parts, " │ ", room)),
        ])
        .render(area, buf);
    }
}
