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
//! Not done yet: battery telemetry (needs a `pm.vbat` log block), so `battery_v` is `None`.

use super::{BackendError, FleetBackend, LinkState, Telemetry};
use crate::command::DroneId;
use crate::mapping::{cflib_rs_yaw_rate_degps, HoverSetpoint, VelocityWorldSetpoint};
use crazyflie_lib::{Crazyflie, NoTocCache};
use crazyflie_link::LinkContext;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::runtime::Handle;
use tokio::sync::mpsc;

/// Commands queued to a link task.
#[derive(Debug, Clone, Copy)]
enum LinkCmd {
    Velocity(VelocityWorldSetpoint),
    Hover(HoverSetpoint),
    Takeoff(f64, f64),
    Land(f64, f64),
    Notify(u32),
    EmergencyStop,
}

#[derive(Debug, Default)]
struct Status {
    link: LinkState,
    error: Option<String>,
}

struct Link {
    tx: mpsc::Sender<LinkCmd>,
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
}

impl Default for CrazyflieOptions {
    fn default() -> Self {
        Self {
            check_radio: true,
            connect_timeout_s: 10.0,
            send_timeout_s: 0.2,
            queue_len: 8,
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

    fn queue(&mut self, id: &DroneId, cmd: LinkCmd) -> Result<(), BackendError> {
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

async fn send(cf: &Crazyflie, cmd: LinkCmd) -> Result<(), crazyflie_lib::Error> {
    match cmd {
        LinkCmd::Velocity(sp) => {
            cf.commander
                .setpoint_velocity_world(
                    sp.vx_mps as f32,
                    sp.vy_mps as f32,
                    sp.vz_mps as f32,
                    cflib_rs_yaw_rate_degps(sp.yaw_rate_radps),
                )
                .await
        }
        LinkCmd::Hover(sp) => {
            cf.commander
                .setpoint_hover(
                    sp.vx_body_mps as f32,
                    sp.vy_body_mps as f32,
                    cflib_rs_yaw_rate_degps(sp.yaw_rate_radps),
                    sp.z_m as f32,
                )
                .await
        }
        LinkCmd::Takeoff(h, d) => {
            cf.high_level_commander
                .take_off(h as f32, None, d as f32, None)
                .await
        }
        LinkCmd::Land(h, d) => {
            cf.high_level_commander
                .land(h as f32, None, d as f32, None)
                .await
        }
        LinkCmd::Notify(ms) => cf.commander.notify_setpoint_stop(ms).await,
        LinkCmd::EmergencyStop => cf.supervisor.send_emergency_stop().await,
    }
}

async fn run_link(
    ctx: Arc<LinkContext>,
    uri: String,
    mut rx: mpsc::Receiver<LinkCmd>,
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
    while let Some(cmd) = rx.recv().await {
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
    fn connect(&mut self, id: &DroneId, _now: f64) -> Result<(), BackendError> {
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
            error: None,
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
    fn send_velocity_world(
        &mut self,
        id: &DroneId,
        sp: &VelocityWorldSetpoint,
        _now: f64,
    ) -> Result<(), BackendError> {
        self.queue(id, LinkCmd::Velocity(*sp))
    }
    fn send_hover(
        &mut self,
        id: &DroneId,
        sp: &HoverSetpoint,
        _now: f64,
    ) -> Result<(), BackendError> {
        self.queue(id, LinkCmd::Hover(*sp))
    }
    fn takeoff(
        &mut self,
        id: &DroneId,
        height_m: f64,
        duration_s: f64,
        _now: f64,
    ) -> Result<(), BackendError> {
        self.queue(id, LinkCmd::Takeoff(height_m, duration_s))
    }
    fn land(
        &mut self,
        id: &DroneId,
        height_m: f64,
        duration_s: f64,
        _now: f64,
    ) -> Result<(), BackendError> {
        self.queue(id, LinkCmd::Land(height_m, duration_s))
    }
    fn notify_setpoints_stop(
        &mut self,
        id: &DroneId,
        remain_valid_ms: u32,
        _now: f64,
    ) -> Result<(), BackendError> {
        self.queue(id, LinkCmd::Notify(remain_valid_ms))
    }
    fn emergency_stop(&mut self, id: &DroneId, _now: f64) -> Result<(), BackendError> {
        self.queue(id, LinkCmd::EmergencyStop)
    }
    fn poll_telemetry(&mut self, id: &DroneId, _now: f64) -> Result<Telemetry, BackendError> {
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
            battery_v: None,
            link: s.link,
        })
    }
}
