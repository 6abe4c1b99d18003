//! Real Crazyflies through Bitcraze's `crazyflie-lib` 0.8 (tokio), feature `crazyflie`.
//!
//! One tokio task per drone owns its link; the trait methods only `try_send` into that task's
//! bounded queue, so they never block and one dead drone cannot stall the others. Several drones
//! share a Crazyradio through one `LinkContext`.
//!
//! No radio: `crazyradio` 0.7 / `rusb` panic ("Can't init Global usb context", then an `unwrap`
//! on a closed channel) instead of returning an error when there is no USB. Two guards:
//! [`radio_present`] looks for a Crazyradio (USB 1915:7777) in sysfs before `connect`, and each
//! link task runs inside a supervisor that turns a panic (tokio `JoinError::is_panic`) into a
//! `Failed` link state with the panic text, visible through `poll_telemetry`.
//!
//! Battery: after connecting, each link task starts a log block with `pm.vbat` (V, f32) at
//! [`CrazyflieOptions::battery_period_ms`] (500 ms = 2 Hz) and waits on it next to its command
//! queue (`tokio::select!`), so reading the battery never delays a setpoint. The latest
//! plausible value is what `poll_telemetry` reports as `battery_v`. A drone whose firmware lacks
//! `pm.vbat`, or whose log setup fails or times out, flies on without battery telemetry (logged
//! once, `battery_v` stays `None`); a failing stream stops only the battery reading — a lost
//! link shows up on the next command as before.

use super::ControllerRead;
use super::{BackendError, FleetBackend, LinkState, Telemetry};
use crazyflie_lib::subsystems::log::{LogPeriod, LogStream};
use crazyflie_lib::{Crazyflie, NoTocCache, Value};
use crazyflie_link::LinkContext;
use crazyswarm2::firmware_units::cflib_rs_yaw_rate_degps;
use crazyswarm2::wire::{battery_voltage_checked, BatteryError};
use crazyswarm2::{DroneId, DroneOp};
use fleet::FirmwareController;
use node_kit::MonoTime;
use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::runtime::Handle;
use tokio::sync::mpsc;

#[derive(Debug, Default)]
struct Status {
    link: LinkState,
    error: Option<String>,
    /// Latest plausible `pm.vbat`, V.
    battery_v: Option<f64>,
    /// Why there is no battery reading (setup failed, stream ended), if so.
    battery_error: Option<String>,
    /// `stabilizer.controller`, once read after connecting (`Unknown` if the read failed).
    controller: Option<ControllerRead>,
}

/// Firmware log variable of the battery voltage (V, float).
pub const VBAT_VARIABLE: &str = "pm.vbat";

/// Why a log sample gave no battery voltage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VbatError {
    /// The sample has no `pm.vbat`.
    #[error("log sample without {VBAT_VARIABLE}")]
    Missing,
    /// NaN/inf or outside the plausible range of a 1S LiPo.
    #[error(transparent)]
    Implausible(#[from] BatteryError),
}

/// Battery voltage (V) of one log sample (`LogData::data`). Pure, so tested without a radio.
pub fn vbat_from_log(data: &HashMap<String, Value>) -> Result<f64, VbatError> {
    let v = data.get(VBAT_VARIABLE).ok_or(VbatError::Missing)?;
    Ok(battery_voltage_checked(v.to_f64_lossy())?)
}

/// What the link task does with one battery stream result. Returns false when the stream is
/// finished (error from `LogStream::next`, e.g. disconnected) and must not be polled again.
fn on_vbat_sample(
    status: &Mutex<Status>,
    sample: Result<HashMap<String, Value>, crazyflie_lib::Error>,
) -> bool {
    let Ok(mut s) = status.lock() else {
        return false;
    };
    match sample {
        Ok(data) => {
            match vbat_from_log(&data) {
                Ok(v) => {
                    s.battery_v = Some(v);
                    s.battery_error = None;
                }
                Err(e) => s.battery_error = Some(e.to_string()),
            }
            true
        }
        Err(e) => {
            s.battery_error = Some(format!("battery log stream ended: {e:?}"));
            false
        }
    }
}

/// Create and start the `pm.vbat` log block (bounded by `timeout`).
async fn start_vbat_log(
    cf: &Crazyflie,
    period_ms: u64,
    timeout: Duration,
) -> Result<LogStream, String> {
    let setup = async {
        let period = LogPeriod::from_millis(period_ms).map_err(|e| format!("{e:?}"))?;
        let mut block = cf.log.create_block().await.map_err(|e| format!("{e:?}"))?;
        block
            .add_variable(VBAT_VARIABLE)
            .await
            .map_err(|e| format!("{VBAT_VARIABLE}: {e:?}"))?;
        block.start(period).await.map_err(|e| format!("{e:?}"))
    };
    tokio::time::timeout(timeout, setup)
        .await
        .map_err(|_| format!("battery log setup timed out after {timeout:?}"))?
}

struct Link {
    tx: mpsc::Sender<DroneOp>,
    status: Arc<Mutex<Status>>,
}

/// Options of the real backend.
#[derive(Debug, Clone, Copy)]
pub struct CrazyflieOptions {
    /// Refuse `connect` for `radio://` URIs when no Crazyradio is found in sysfs.
    pub check_radio: bool,
    /// Connect time limit, s.
    pub connect_timeout_s: f64,
    /// Time limit for one packet send, s.
    pub send_timeout_s: f64,
    /// Queue length per drone (old streamed setpoints are refused, not buffered).
    pub queue_len: usize,
    /// Period of the `pm.vbat` log block, ms (10..=2550; 0 = no battery telemetry).
    pub battery_period_ms: u64,
    /// Time limit for setting up the battery log block, s.
    pub battery_setup_timeout_s: f64,
}

impl Default for CrazyflieOptions {
    fn default() -> Self {
        Self {
            check_radio: true,
            connect_timeout_s: 10.0,
            send_timeout_s: 0.2,
            queue_len: 8,
            battery_period_ms: 500,
            battery_setup_timeout_s: 2.0,
        }
    }
}

/// Backend for real Crazyflies.
pub struct CrazyflieBackend {
    handle: Handle,
    ctx: Arc<LinkContext>,
    uris: BTreeMap<DroneId, String>,
    links: BTreeMap<DroneId, Link>,
    opts: CrazyflieOptions,
}

/// True when a Crazyradio (USB vendor 0x1915, product 0x7777) is listed in `/sys/bus/usb/devices`.
/// Reads sysfs only, so it cannot hit the libusb panic.
pub fn radio_present() -> bool {
    let Ok(dir) = std::fs::read_dir("/sys/bus/usb/devices") else {
        return false;
    };
    dir.flatten().any(|e| {
        let read = |f: &str| std::fs::read_to_string(e.path().join(f)).map(|s| s.trim().to_ascii_lowercase());
        matches!((read("idVendor"), read("idProduct")), (Ok(v), Ok(p)) if v == "1915" && p == "7777")
    })
}

fn panic_text(e: &tokio::task::JoinError) -> String {
    if e.is_panic() {
        "link task panicked (no USB/radio?)".to_owned()
    } else {
        e.to_string()
    }
}

impl CrazyflieBackend {
    /// A backend for `(drone, uri)` pairs, spawning its link tasks on `handle`.
    pub fn new(
        handle: Handle,
        drones: impl IntoIterator<Item = (DroneId, String)>,
        opts: CrazyflieOptions,
    ) -> Self {
        Self {
            handle,
            ctx: Arc::new(LinkContext::new()),
            uris: drones.into_iter().collect(),
            links: BTreeMap::new(),
            opts,
        }
    }

    fn queue(&mut self, id: &DroneId, cmd: DroneOp) -> Result<(), BackendError> {
        let link = self
            .links
            .get(id)
            .ok_or_else(|| BackendError::NotConnected { id: id.clone() })?;
        if let Ok(s) = link.status.lock() {
            if s.link == LinkState::Failed {
                return Err(BackendError::LinkLost {
                    id: id.clone(),
                    reason: s.error.clone().unwrap_or_default(),
                });
            }
        }
        link.tx.try_send(cmd).map_err(|e| match e {
            mpsc::error::TrySendError::Full(_) => BackendError::Refused {
                id: id.clone(),
                reason: "link queue full".into(),
            },
            mpsc::error::TrySendError::Closed(_) => BackendError::LinkLost {
                id: id.clone(),
                reason: "link task ended".into(),
            },
        })
    }
}

async fn send(cf: &Crazyflie, cmd: DroneOp) -> Result<(), crazyflie_lib::Error> {
    match cmd {
        DroneOp::VelocityWorld(sp) => {
            cf.commander
                .setpoint_velocity_world(
                    sp.vx_mps as f32,
                    sp.vy_mps as f32,
                    sp.vz_mps as f32,
                    cflib_rs_yaw_rate_degps(sp.yaw_rate_radps),
                )
                .await
        }
        DroneOp::Hover(sp) => {
            cf.commander
                .setpoint_hover(
                    sp.vx_body_mps as f32,
                    sp.vy_body_mps as f32,
                    cflib_rs_yaw_rate_degps(sp.yaw_rate_radps),
                    sp.z_m as f32,
                )
                .await
        }
        DroneOp::Takeoff {
            height_m: h,
            duration_s: d,
        } => {
            cf.high_level_commander
                .take_off(h as f32, None, d as f32, None)
                .await
        }
        DroneOp::Land {
            height_m: h,
            duration_s: d,
        } => {
            cf.high_level_commander
                .land(h as f32, None, d as f32, None)
                .await
        }
        DroneOp::FullState(sp) => {
            let f = |a: [f64; 3]| a.map(|v| v as f32);
            let q = fleet::geometry::quaternion_from_yaw(sp.yaw_rad).map(|v| v as f32);
            cf.commander
                .setpoint_full_state(
                    f(sp.pos_m),
                    f(sp.vel_mps),
                    f(sp.acc_mps2),
                    q,
                    // rad/s: crazyflie-lib packs the packet's mrad/s itself
                    [0.0, 0.0, sp.yaw_rate_radps as f32],
                )
                .await
        }
        DroneOp::Arm(arm) => cf.supervisor.send_arming_request(arm).await,
        DroneOp::NotifySetpointsStop {
            remain_valid_ms: ms,
        } => cf.commander.notify_setpoint_stop(ms).await,
        DroneOp::EmergencyStop => cf.supervisor.send_emergency_stop().await,
    }
}

async fn run_link(
    ctx: Arc<LinkContext>,
    uri: String,
    mut rx: mpsc::Receiver<DroneOp>,
    status: Arc<Mutex<Status>>,
    opts: CrazyflieOptions,
) -> Result<(), String> {
    let cf = tokio::time::timeout(
        Duration::from_secs_f64(opts.connect_timeout_s),
        Crazyflie::connect_from_uri(&ctx, &uri, NoTocCache),
    )
    .await
    .map_err(|_| format!("connect to {uri} timed out"))?
    .map_err(|e| format!("connect to {uri}: {e:?}"))?;
    if let Ok(mut s) = status.lock() {
        s.link = LinkState::Connected;
    }
    // The pre-flight check waits for this before take-off.
    let limit = Duration::from_secs_f64(opts.battery_setup_timeout_s.max(0.01));
    let controller =
        match tokio::time::timeout(limit, cf.param.get::<u8>("stabilizer.controller")).await {
            Ok(Ok(v)) => match FirmwareController::from_param(f64::from(v)) {
                Ok(c) => ControllerRead::Known(c),
                Err(e) => {
                    tracing::warn!(uri = %uri, "{e}");
                    ControllerRead::Unknown
                }
            },
            Ok(Err(e)) => {
                tracing::warn!(uri = %uri, "stabilizer.controller not read: {e:?}");
                ControllerRead::Unknown
            }
            Err(_) => {
                tracing::warn!(uri = %uri, "stabilizer.controller not read within {limit:?}");
                ControllerRead::Unknown
            }
        };
    if let Ok(mut s) = status.lock() {
        s.controller = Some(controller);
    }
    let mut vbat = None;
    if opts.battery_period_ms > 0 {
        let limit = Duration::from_secs_f64(opts.battery_setup_timeout_s.max(0.01));
        match start_vbat_log(&cf, opts.battery_period_ms, limit).await {
            Ok(stream) => vbat = Some(stream),
            Err(e) => {
                tracing::warn!(uri = %uri, error = %e, "no battery telemetry; flying without it");
                if let Ok(mut s) = status.lock() {
                    s.battery_error = Some(e);
                }
            }
        }
    }
    enum Event {
        Cmd(Option<DroneOp>),
        Vbat(Result<HashMap<String, Value>, crazyflie_lib::Error>),
    }
    loop {
        let event = match &vbat {
            Some(stream) => tokio::select! {
                c = rx.recv() => Event::Cmd(c),
                d = stream.next() => Event::Vbat(d.map(|d| d.data)),
            },
            None => Event::Cmd(rx.recv().await),
        };
        let cmd = match event {
            Event::Vbat(sample) => {
                if !on_vbat_sample(&status, sample) {
                    tracing::warn!(uri = %uri, "battery log stream ended");
                    vbat = None;
                }
                continue;
            }
            Event::Cmd(None) => break,
            Event::Cmd(Some(cmd)) => cmd,
        };
        match tokio::time::timeout(Duration::from_secs_f64(opts.send_timeout_s), send(&cf, cmd))
            .await
        {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(format!("{cmd:?}: {e:?}")),
            Err(_) => return Err(format!("{cmd:?}: send timed out")),
        }
    }
    cf.disconnect().await;
    Ok(())
}

impl FleetBackend for CrazyflieBackend {
    fn connect(&mut self, id: &DroneId, _now: MonoTime) -> Result<(), BackendError> {
        let uri = self
            .uris
            .get(id)
            .cloned()
            .ok_or_else(|| BackendError::UnknownDrone { id: id.clone() })?;
        if self.opts.check_radio && uri.starts_with("radio://") && !radio_present() {
            return Err(BackendError::NoRadio {
                id: id.clone(),
                reason: "no USB device 1915:7777 in /sys/bus/usb/devices".into(),
            });
        }
        let (tx, rx) = mpsc::channel(self.opts.queue_len.max(1));
        let status = Arc::new(Mutex::new(Status {
            link: LinkState::Connecting,
            ..Status::default()
        }));
        let (ctx, st, opts, name) = (self.ctx.clone(), status.clone(), self.opts, id.clone());
        // Supervisor: the inner task may panic inside crazyradio; its JoinError is caught here.
        self.handle.spawn(async move {
            let inner = tokio::spawn(run_link(ctx, uri, rx, st.clone(), opts));
            let outcome = match inner.await {
                Ok(Ok(())) => None,
                Ok(Err(e)) => Some(e),
                Err(e) => Some(panic_text(&e)),
            };
            if let Ok(mut s) = st.lock() {
                s.link = if outcome.is_some() {
                    LinkState::Failed
                } else {
                    LinkState::Disconnected
                };
                if let Some(e) = &outcome {
                    tracing::error!(drone = %name, error = %e, "crazyflie link failed");
                }
                s.error = outcome;
            }
        });
        self.links.insert(id.clone(), Link { tx, status });
        Ok(())
    }
    fn send(&mut self, id: &DroneId, op: &DroneOp, _now: MonoTime) -> Result<(), BackendError> {
        // the link task turns each request into its packet (`send` above)
        self.queue(id, *op)
    }
    fn firmware_controller(&mut self, id: &DroneId, _now: MonoTime) -> ControllerRead {
        let Some(link) = self.links.get(id) else {
            return ControllerRead::Unknown;
        };
        match link.status.lock() {
            Ok(s) => match (s.controller, s.link) {
                (Some(c), _) => c,
                (None, LinkState::Connecting | LinkState::Connected) => ControllerRead::Pending,
                (None, _) => ControllerRead::Unknown,
            },
            Err(_) => ControllerRead::Unknown,
        }
    }
    fn poll_telemetry(&mut self, id: &DroneId, _now: MonoTime) -> Result<Telemetry, BackendError> {
        let Some(link) = self.links.get(id) else {
            return if self.uris.contains_key(id) {
                Ok(Telemetry::default())
            } else {
                Err(BackendError::UnknownDrone { id: id.clone() })
            };
        };
        let s = link.status.lock().map_err(|_| BackendError::TaskFailed {
            id: id.clone(),
            reason: "status lock poisoned".into(),
        })?;
        if s.link == LinkState::Failed {
            return Err(BackendError::TaskFailed {
                id: id.clone(),
                reason: s.error.clone().unwrap_or_default(),
            });
        }
        Ok(Telemetry {
            battery_v: s.battery_v,
            link: s.link,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(v: Option<Value>) -> HashMap<String, Value> {
        v.map(|v| (VBAT_VARIABLE.to_owned(), v))
            .into_iter()
            .collect()
    }

    #[test]
    fn vbat_parses_float_and_rejects_missing_or_implausible() {
        assert_eq!(vbat_from_log(&sample(Some(Value::F32(3.75)))), Ok(3.75));
        assert_eq!(vbat_from_log(&sample(None)), Err(VbatError::Missing));
        assert!(matches!(
            vbat_from_log(&sample(Some(Value::F32(f32::NAN)))),
            Err(VbatError::Implausible(_))
        ));
        assert!(matches!(
            vbat_from_log(&sample(Some(Value::F32(0.0)))),
            Err(VbatError::Implausible(_))
        ));
    }

    #[test]
    fn vbat_samples_update_status_and_a_stream_error_stops_only_the_battery() {
        let st = Mutex::new(Status::default());
        assert!(on_vbat_sample(&st, Ok(sample(Some(Value::F32(3.9))))));
        assert!(
            on_vbat_sample(&st, Ok(sample(None))),
            "bad sample: keep streaming"
        );
        let battery = |st: &Mutex<Status>| st.lock().map(|s| s.battery_v).unwrap_or_default();
        assert!(
            (battery(&st).unwrap_or_default() - 3.9).abs() < 1e-6,
            "last good reading kept"
        );
        assert!(!on_vbat_sample(
            &st,
            Err(crazyflie_lib::Error::Disconnected)
        ));
        let s = st.lock().expect("not poisoned");
        assert!(s
            .battery_error
            .as_deref()
            .is_some_and(|e| e.contains("Disconnected")));
        assert_eq!(
            s.link,
            LinkState::Disconnected,
            "link state untouched by the battery"
        );
    }

    /// poll_telemetry reports what the link task stored (here written directly, no radio).
    #[test]
    fn poll_telemetry_surfaces_the_link_tasks_battery_reading() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .expect("runtime");
        let id = DroneId::from("cf1");
        let mut b = CrazyflieBackend::new(
            rt.handle().clone(),
            [(id.clone(), "radio://0/80/2M/E7E7E7E7E7".to_owned())],
            CrazyflieOptions::default(),
        );
        let status = Arc::new(Mutex::new(Status {
            link: LinkState::Connected,
            ..Status::default()
        }));
        let (tx, _rx) = mpsc::channel(1);
        b.links.insert(
            id.clone(),
            Link {
                tx,
                status: status.clone(),
            },
        );
        assert_eq!(
            b.poll_telemetry(&id, MonoTime(0.0)).map(|t| t.battery_v),
            Ok(None)
        );
        assert!(on_vbat_sample(&status, Ok(sample(Some(Value::F32(3.1))))));
        let t = b.poll_telemetry(&id, MonoTime(0.5)).expect("telemetry");
        assert_eq!(
            (t.link, t.battery_v.map(|v| (v * 100.0).round())),
            (LinkState::Connected, Some(310.0))
        );
    }

    #[test]
    #[ignore = "needs a Crazyradio and a powered Crazyflie"]
    fn real_drone_reports_a_battery_voltage_within_15_s() {
        let rt = tokio::runtime::Runtime::new().expect("runtime");
        let uri = std::env::var("CF_URI").unwrap_or_else(|_| "radio://0/80/2M/E7E7E7E7E7".into());
        let id = DroneId::from("cf");
        let mut b = CrazyflieBackend::new(
            rt.handle().clone(),
            [(id.clone(), uri)],
            CrazyflieOptions::default(),
        );
        b.connect(&id, MonoTime(0.0)).expect("radio present");
        let t0 = std::time::Instant::now();
        while t0.elapsed() < Duration::from_secs(15) {
            if let Ok(Telemetry {
                battery_v: Some(v), ..
            }) = b.poll_telemetry(&id, MonoTime(0.0))
            {
                assert!((3.0..=4.4).contains(&v), "{v}");
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        panic!("no pm.vbat within 15 s");
    }
}
