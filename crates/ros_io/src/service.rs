//! Typed services: [`ServiceClient`] and [`ServiceServer`], in the request/reply mapping the
//! peer's RMW uses ([`ServiceStyle`]; Fast DDS's by default).

use std::marker::PhantomData;
use std::time::{Duration, Instant};

use msg::RosService;
use ros2_client::{ServiceMapping, ServiceTypeName};

use crate::error::create_err;
use crate::node::{block_on_timeout, parse_name, retry_until};
use crate::pubsub::Wire;
use crate::{qos, RosError, RosNode};

/// How service requests and replies travel over DDS. The RMWs do it in incompatible ways: a
/// client and a server of different styles never match (take-off, land, notify and emergency
/// calls then go unanswered).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ServiceStyle {
    /// `rmw_fastrtps_cpp`, ROS 2's default (the DDS-RPC "Enhanced" mapping).
    #[default]
    FastDds,
    /// `rmw_cyclonedds_cpp` (its own mapping; ros2-client notes it is reverse-engineered and
    /// tested on one host).
    Cyclone,
    /// The DDS-RPC "Basic" mapping (RTI Connext with `RMW_CONNEXT_REQUEST_REPLY_MAPPING=basic`).
    Basic,
}

impl From<fleet::fleet_file::ServiceMapping> for ServiceStyle {
    /// A fleet file's `fleet.service_mapping`.
    fn from(m: fleet::fleet_file::ServiceMapping) -> Self {
        use fleet::fleet_file::ServiceMapping as M;
        match m {
            M::FastDds => Self::FastDds,
            M::Cyclone => Self::Cyclone,
            M::Basic => Self::Basic,
        }
    }
}

impl ServiceStyle {
    fn mapping(self) -> ServiceMapping {
        match self {
            Self::FastDds => ServiceMapping::Enhanced,
            Self::Cyclone => ServiceMapping::Cyclone,
            Self::Basic => ServiceMapping::Basic,
        }
    }
}

impl RosNode {
    /// The style of every client and server this node creates from now on.
    pub fn set_service_style(&mut self, style: ServiceStyle) {
        self.service_style = style;
    }

    /// The style clients and servers are created with.
    pub fn service_style(&self) -> ServiceStyle {
        self.service_style
    }

    /// Client of service `S` at `service` (e.g. `/cf1/takeoff`), in this node's
    /// [`ServiceStyle`] (Fast DDS's unless set).
    pub fn client<S: RosService>(&mut self, service: &str) -> Result<ServiceClient<S>, RosError> {
        let resolved = self.resolve_name(service);
        let name = parse_name(&resolved)?;
        let q = qos::services();
        let inner = self
            .node
            .create_client::<Wire<S::Request>, Wire<S::Response>>(
                self.service_style.mapping(),
                &name,
                &ServiceTypeName::new(S::PACKAGE, S::NAME),
                q.clone(),
                q,
            )
            .map_err(|e| create_err(format!("service client {service}"))(e.to_string()))?;
        self.step();
        Ok(ServiceClient {
            inner,
            service: resolved,
            _s: PhantomData,
        })
    }

    /// Server of service `S` at `service`; see [`RosNode::client`].
    pub fn server<S: RosService>(&mut self, service: &str) -> Result<ServiceServer<S>, RosError> {
        let resolved = self.resolve_name(service);
        let name = parse_name(&resolved)?;
        let q = qos::services();
        let inner = self
            .node
            .create_server::<Wire<S::Request>, Wire<S::Response>>(
                self.service_style.mapping(),
                &name,
                &ServiceTypeName::new(S::PACKAGE, S::NAME),
                q.clone(),
                q,
            )
            .map_err(|e| create_err(format!("service server {service}"))(e.to_string()))?;
        self.step();
        Ok(ServiceServer {
            inner,
            service: resolved,
            _s: PhantomData,
        })
    }

    /// Waits until a server for `client`'s service is matched, at most `timeout`.
    pub fn wait_for_service<S: RosService>(
        &self,
        client: &ServiceClient<S>,
        timeout: Duration,
    ) -> Result<(), RosError> {
        // (absolute names only: a relative one would need the node's namespace resolved)
        let found = if crate::composed() && client.service.starts_with('/') {
            // ros2-client's wait follows the match events its node's spinner takes from the
            // participant; the spinners of a composed process's nodes split those events
            // between them, so each sees only some matches. The discovery database holds all.
            let (request, reply) = (
                format!("rq{}Request", client.service),
                format!("rr{}Reply", client.service),
            );
            retry_until(timeout, |slice| {
                let end = Instant::now() + slice;
                loop {
                    if self.remote_reader_on(&request) && self.remote_writer_on(&reply) {
                        return Some(());
                    }
                    if Instant::now() >= end {
                        return None;
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
            })
        } else {
            retry_until(timeout, |slice| {
                block_on_timeout(client.inner.wait_for_service(&self.node), slice)
            })
        };
        found.ok_or_else(|| RosError::Timeout(timeout, format!("service {}", client.service)))
    }
}

/// Request id of a received service request, needed to answer it.
pub type RequestId = ros2_client::RmwRequestId;

/// Typed service client.
pub struct ServiceClient<S: RosService> {
    inner: ros2_client::Client<Wire<S::Request>, Wire<S::Response>>,
    service: String,
    _s: PhantomData<S>,
}

impl<S: RosService> ServiceClient<S> {
    /// Sends `request` and waits at most `timeout` for its response, polling every 5 ms.
    /// Call [`RosNode::wait_for_service`] first: requests sent before the server is
    /// matched are lost.
    pub fn call(&self, request: S::Request, timeout: Duration) -> Result<S::Response, RosError> {
        let id = self.send(request)?;
        let deadline = Instant::now() + timeout;
        loop {
            while let Some((rid, resp)) = self.try_response()? {
                if rid == id {
                    return Ok(resp);
                }
                tracing::debug!(service = %self.service, "discarding response to an older request");
            }
            if Instant::now() >= deadline {
                return Err(RosError::Timeout(
                    timeout,
                    format!("response from {}", self.service),
                ));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Sends `request` without waiting; match the answer from [`Self::try_response`].
    pub fn send(&self, request: S::Request) -> Result<RequestId, RosError> {
        self.inner
            .send_request(Wire(request))
            .map_err(|e| RosError::Write {
                topic: self.service.clone(),
                reason: e.to_string(),
            })
    }

    /// Takes one received response if any (non-blocking).
    pub fn try_response(&self) -> Result<Option<(RequestId, S::Response)>, RosError> {
        match self.inner.receive_response() {
            Ok(r) => Ok(r.map(|(id, Wire(resp))| (id, resp))),
            Err(e) => Err(RosError::Read {
                topic: self.service.clone(),
                reason: e.to_string(),
            }),
        }
    }
}

/// Typed service server.
pub struct ServiceServer<S: RosService> {
    inner: ros2_client::Server<Wire<S::Request>, Wire<S::Response>>,
    service: String,
    _s: PhantomData<S>,
}

impl<S: RosService> ServiceServer<S> {
    /// Takes one pending request if any (non-blocking).
    pub fn try_request(&self) -> Result<Option<(RequestId, S::Request)>, RosError> {
        match self.inner.receive_request() {
            Ok(r) => Ok(r.map(|(id, Wire(req))| (id, req))),
            Err(e) => Err(RosError::Read {
                topic: self.service.clone(),
                reason: e.to_string(),
            }),
        }
    }

    /// Answers request `id`.
    pub fn respond(&self, id: RequestId, response: S::Response) -> Result<(), RosError> {
        self.inner
            .send_response(id, Wire(response))
            .map_err(|e| RosError::Write {
                topic: self.service.clone(),
                reason: e.to_string(),
            })
    }
}
