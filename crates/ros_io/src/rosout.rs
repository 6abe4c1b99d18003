//! Logs mirrored to `/rosout` (rcl_interfaces/msg/Log), as every rclcpp/rclpy node does:
//! `rqt_console`, `ros2 topic echo /rosout` and a lab's log collectors see the suite's lines.
//!
//! [`layer`] is a `tracing` layer for the process's subscriber (`node_kit::logging::
//! init_logging_with`); it publishes each event that passes the process's log filter on the
//! `/rosout` writer of this process's first node (its name, dotted, is the logger name:
//! `cf1.anseroid`), with the event's level, message and fields, file and line. Until a node
//! exists, and with `--ros-args --disable-rosout-logs`, it publishes nothing; stderr logging is
//! unchanged either way.

use std::cell::Cell;
use std::fmt::Write as _;
use std::sync::{Arc, OnceLock};

use ros2_client::log::Log;
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::Context;

struct Sink {
    writer: Arc<Option<ros2_client::Publisher<Log>>>,
    logger: String,
}

static SINK: OnceLock<Sink> = OnceLock::new();

thread_local! {
    /// Set while an event is being published: the middleware's own events during that
    /// publish must not be published again (no recursion).
    static PUBLISHING: Cell<bool> = const { Cell::new(false) };
}

/// Called by [`crate::RosNode`] for each node it starts: the first one with rosout enabled
/// becomes the process's `/rosout` publisher.
pub(crate) fn offer(node: &ros2_client::Node) {
    use ros2_client::RosoutRaw as _;
    let handle = node.logging_handle();
    let writer = handle.rosout_writer();
    if writer.is_none() {
        return;
    }
    let fq = node.fully_qualified_name();
    let _ = SINK.set(Sink {
        writer,
        logger: logger_name(&fq),
    });
}

/// rcl's logger name of a node: its fully qualified name without the leading slash, dotted.
pub fn logger_name(fully_qualified: &str) -> String {
    fully_qualified.trim_start_matches('/').replace('/', ".")
}

/// The `tracing` layer that mirrors events to `/rosout`.
pub fn layer() -> RosoutLayer {
    RosoutLayer
}

/// See the module docs.
#[derive(Debug, Clone, Copy, Default)]
pub struct RosoutLayer;

/// rcl_interfaces/Log's level of a `tracing` level (TRACE is DEBUG there).
pub fn ros_level(level: &Level) -> u8 {
    match *level {
        Level::ERROR => Log::ERROR,
        Level::WARN => Log::WARN,
        Level::INFO => Log::INFO,
        Level::DEBUG | Level::TRACE => Log::DEBUG,
    }
}

/// The event's text as the stderr formatter writes it: the message, then `key=value` fields.
#[derive(Default)]
struct Text {
    message: String,
    fields: String,
}

impl Visit for Text {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else {
            let _ = write!(self.fields, " {}={value:?}", field.name());
        }
    }
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            let _ = write!(self.fields, " {}={value}", field.name());
        }
    }
}

impl<S: Subscriber> tracing_subscriber::Layer<S> for RosoutLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let Some(sink) = SINK.get() else { return };
        let Some(writer) = sink.writer.as_ref() else {
            return;
        };
        if PUBLISHING.with(Cell::get) {
            return;
        }
        PUBLISHING.with(|p| p.set(true));
        let meta = event.metadata();
        let mut text = Text::default();
        event.record(&mut text);
        let log = Log {
            stamp: ros2_client::builtin_interfaces::Time::now(),
            level: ros_level(meta.level()),
            name: sink.logger.clone(),
            msg: format!("{}{}", text.message, text.fields),
            file: meta.file().unwrap_or_default().to_owned(),
            function: meta.target().to_owned(),
            line: meta.line().unwrap_or(0),
        };
        // a failed publish has nowhere better to go than the stderr line already written
        let _ = writer.publish(log);
        PUBLISHING.with(|p| p.set(false));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logger_names_and_levels_follow_rcl() {
        assert_eq!(logger_name("/cf1/anseroid"), "cf1.anseroid");
        assert_eq!(logger_name("/fleet_bridge"), "fleet_bridge");
        assert_eq!(ros_level(&Level::WARN), 30);
        assert_eq!(ros_level(&Level::TRACE), 10);
    }
}
