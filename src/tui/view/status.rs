//! The status bar of the run view: runner state, run k/N, speed, backend and link state,
//! seed, elapsed; and the runner's keys (pause, step, skip, speed, planner, restart,
//! backend, save).

use crate::tui::component::{Binding, Component, Help, Reply, find, help_of};
use crate::tui::input::Key;
use crate::tui::run_view::{RunView, speed_label};
use amrlab_engine::robot::LinkStatus;
use amrlab_engine::text::printable;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Widget;

/// `microbit /dev/ttyACM0 connected, rtt 1.2 ms, dropped 3`.
pub fn link_text(l: &LinkStatus) -> String {
    let rtt = l
        .round_trip_ms
        .map_or("rtt -".to_string(), |ms| format!("rtt {ms:.1} ms"));
    format!(
        "{} {}, {rtt}, dropped {}",
        printable(&l.name),
        if l.connected {
            "connected"
        } else {
            "disconnected"
        },
        l.frames_dropped
    )
}

/// `car 0 0.2 s lag 1, car 1 never heard`: each car's last heartbeat (how long ago, how
/// far behind its commands, its battery where measured).
pub fn cars_text(cars: &[amrlab_engine::robot::CarHealth]) -> String {
    let each: Vec<String> = cars
        .iter()
        .map(|c| match c.heard_s_ago {
            None => format!("car {} never heard", c.robot),
            Some(s) => {
                let lag = c.lag.map_or(String::new(), |l| format!(" lag {l}"));
                let mv = c.battery_mv.map_or(String::new(), |mv| {
                    format!(" {:.2} V", f64::from(mv) / 1000.0)
                });
                format!("car {} {s:.1} s{lag}{mv}", c.robot)
            }
        })
        .collect();
    each.join(", ")
}

#[derive(Clone, Copy)]
enum Act {
    PauseResume,
    Step,
    Skip,
    Speed(bool),
    Planner(bool),
    Restart,
    Backend,
    Save,
}

const KEYS: &[Binding<Act>] = &[
    Binding {
        keys: &[Key::Char(' ')],
        label: "space",
        help: "run / pause (opens paused)",
        action: Act::PauseResume,
    },
    Binding {
        keys: &[Key::Char('n')],
        label: "n",
        help: "one step: episode or tick",
        action: Act::Step,
    },
    Binding {
        keys: &[Key::Char('e')],
        label: "e",
        help: "skip to the next execution",
        action: Act::Skip,
    },
    Binding {
        keys: &[Key::Char('+'), Key::Char('=')],
        label: "+= -_",
        help: "faster / slower",
        action: Act::Speed(true),
    },
    Binding {
        keys: &[Key::Char('-'), Key::Char('_')],
        label: "",
        help: "",
        action: Act::Speed(false),
    },
    Binding {
        keys: &[Key::Tab],
        label: "tab S-tab",
        help: "next / previous planner",
        action: Act::Planner(true),
    },
    Binding {
        keys: &[Key::BackTab],
        label: "",
        help: "",
        action: Act::Planner(false),
    },
    Binding {
        keys: &[Key::Char('r')],
        label: "r",
        help: "restart from run 1",
        action: Act::Restart,
    },
    Binding {
        keys: &[Key::Char('b')],
        label: "b",
        help: "backend: sim / micro:bit",
        action: Act::Backend,
    },
    Binding {
        keys: &[Key::Char('s')],
        label: "s",
        help: "save the results",
        action: Act::Save,
    },
];

/// The run view's status bar and runner keys.
pub struct StatusBar;

impl Component<RunView> for StatusBar {
    fn name(&self) -> &'static str {
        "run"
    }

    fn help(&self) -> Vec<Help> {
        help_of(KEYS)
    }

    fn on_key(&mut self, key: Key, v: &mut RunView) -> Reply {
        let Some(act) = find(KEYS, key) else {
            return Reply::Ignored;
        };
        match act {
            Act::PauseResume => v.pause_resume(),
            Act::Step => v.step(),
            Act::Skip => v.skip(),
            Act::Speed(faster) => v.set_speed(faster),
            Act::Planner(forward) => v.next_planner(forward),
            Act::Restart => v.restart(),
            Act::Backend => v.switch_backend(),
            Act::Save => v.save(),
        }
        Reply::Handled
    }

    fn render(&self, v: &RunView, area: Rect, buf: &mut Buffer) {
        render(v, area, buf);
    }
}

pub fn render(v: &RunView, area: Rect, buf: &mut Buffer) {
    let m = &v.model;
    let frozen_clock = v.opts.frozen_clock;
    let state = if m.finished {
        Span::styled(
            " ■ finished ",
            Style::new().fg(Color::Black).bg(Color::Green),
        )
    } else if v.paused {
        Span::styled(
            " ‖ paused ",
            Style::new().fg(Color::Black).bg(Color::Yellow),
        )
    } else {
        Span::styled(" ▶ running ", Style::new().fg(Color::Black).bg(Color::Cyan))
    };
    let name = |p: usize| m.planners.get(p).map_or("?", |t| t.name.as_str());
    let now = match (m.current, m.tick, m.last_episode) {
        _ if m.finished => String::new(),
        (Some((p, r)), Some(t), _) => format!(" {} run {r} tick {t}", name(p)),
        (Some((p, r)), None, Some(ep)) => format!(" {} run {r} ep {}", name(p), ep.n),
        _ => String::new(),
    };
    let robot = v.exp.robot.backend();
    let backend = match &m.link {
        _ if v.exp.robot.is_sim() => format!("{}: ready", robot.label()),
        Some(l) => link_text(l),
        None => format!("{}: not opened yet", printable(&robot.label())),
    };
    let elapsed = if frozen_clock {
        "elapsed (frozen)".to_string()
    } else {
        let s = v.elapsed().as_secs();
        format!("elapsed {:02}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
    };
    // What matters most first; parts that do not fit are left out whole (`…`).
    let mut parts = vec![format!("run {}/{}{now}", m.job_now(), m.jobs())];
    if v.paused && !m.finished {
        parts.push("space runs · n steps · e skips to the next execution".into());
    }
    parts.extend([
        format!("speed {}", speed_label(v.speed)),
        elapsed,
        format!("seed {}", v.exp.seed),
        format!("backend {backend}"),
        "? help".into(),
    ]);
    // Last: the cars' heartbeats are left out before anything else when space is short.
    if let Some(l) = m.link.as_ref().filter(|l| !l.cars.is_empty()) {
        parts.push(cars_text(&l.cars));
    }
    let room = usize::from(area.width).saturating_sub(state.width() + 1);
    Line::from(vec![
        state,
        Span::raw(" "),
        Span::raw(super::fit_parts(&parts, " │ ", room)),
    ])
    .style(Style::new().bg(Color::Reset))
    .render(area, buf);
}

#[cfg(test)]
mod tests {
    use super::*;
    use amrlab_engine::robot::CarHealth;

    #[test]
    fn the_link_text_names_each_car_and_its_heartbeat() {
        let l = LinkStatus {
            name: "microbit /dev/ttyACM0".into(),
            connected: true,
            round_trip_ms: Some(4.25),
            frames_dropped: 2,
            cars: vec![
                CarHealth {
                    robot: 0,
                    heard_s_ago: Some(0.18),
                    lag: Some(1),
                    battery_mv: None,
                },
                CarHealth {
                    robot: 1,
                    heard_s_ago: Some(2.0),
                    lag: Some(0),
                    battery_mv: Some(3710),
                },
                CarHealth {
                    robot: 2,
                    ..CarHealth::default()
                },
            ],
        };
        assert_eq!(
            link_text(&l),
            "microbit /dev/ttyACM0 connected, rtt 4.2 ms, dropped 2"
        );
        assert_eq!(
            cars_text(&l.cars),
            "car 0 0.2 s lag 1, car 1 2.0 s lag 0 3.71 V, car 2 never heard"
        );
    }
}
