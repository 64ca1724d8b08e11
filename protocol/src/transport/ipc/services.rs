//! Service creation and opening with the protocol's fixed quality-of-service settings, and the
//! ports each service hands out. The orchestrator creates every service of a run before it
//! starts the participants; the participants open them. One function per service kind keeps
//! both sides' settings identical.

use std::time::Duration;

use iceoryx2::port::{BackpressureAction, BackpressureInfo};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use super::node::{Node, PeerId};
use super::ports::{ArrayReader, ArrayWriter, Listener, MessageReader, MessageWriter, Notifier};
use super::type_names::Payload;
use crate::transport::{Failure, Mode};
use crate::{Command, DataHeader, Error, Status};

/// Event id that iceoryx2 sends to listeners when it cleans up a dead node of the service.
pub const DEAD_NODE_EVENT: usize = 200;

/// Receive buffer of the command and status topics: room for the Steps of every window granted
/// ahead ([`crate::scheme::AHEAD`]), or their Done statuses, and a Stop or Failed
/// after them.
pub const MESSAGES_IN_FLIGHT: usize = 32;

/// How long a data publisher keeps retrying into a full receive buffer before giving up. In
/// lockstep the buffer never fills unless the receiver stopped consuming (hung or dead).
const BACKPRESSURE_LIMIT: Duration = Duration::from_secs(2);

/// A per-step array topic: a [`DataHeader`] and a slice of `T`.
pub(crate) struct DataService<T: Payload> {
    factory: publish_subscribe::PortFactory<ipc::Service, [T], DataHeader>,
}

/// A topic of fixed-size messages ([`Command`] or [`Status`]).
pub(crate) struct MessageService<M: Payload> {
    factory: publish_subscribe::PortFactory<ipc::Service, M, ()>,
}

/// An event service: wake-ups with an event id.
pub(crate) struct EventService {
    factory: event::PortFactory<ipc::Service>,
}

fn service_name(name: &str) -> Result<ServiceName, Error> {
    ServiceName::new(name).map_err(|e| Failure::new(e).context(format!("service name '{name}'")))
}

impl Node {
    /// A per-step array topic: one publisher, one subscriber, a receive buffer of two samples
    /// (so a Jacobi step that finishes before its peer took the previous sample need not wait),
    /// no history, no overflow (data is never silently replaced).
    pub(crate) fn data_service<T: Payload>(
        &self,
        name: &str,
        mode: Mode,
    ) -> Result<DataService<T>, Error> {
        let b = self
            .inner
            .service_builder(&service_name(name)?)
            .publish_subscribe::<[T]>()
            .user_header::<DataHeader>()
            .max_publishers(1)
            .max_subscribers(1)
            .subscriber_max_buffer_size(2)
            .subscriber_max_borrowed_samples(1)
            .history_size(0)
            .enable_safe_overflow(false);
        let factory = match mode {
            Mode::Create => b
                .create()
                .map_err(|e| Failure::new(e).context(format!("creating {name}")))?,
            Mode::Open => b
                .open()
                .map_err(|e| Failure::new(e).context(format!("opening {name}")))?,
        };
        Ok(DataService { factory })
    }

    /// A command or status topic: small fixed-size samples, one publisher, one subscriber. Safe
    /// overflow is on: at most [`MESSAGES_IN_FLIGHT`] samples are in flight (the Steps of the
    /// windows granted ahead and their Done statuses, then a Stop), so the buffer can only fill
    /// when the peer stopped reading, and then the sender must not block.
    fn message_service<M: Payload>(
        &self,
        name: &str,
        mode: Mode,
    ) -> Result<MessageService<M>, Error> {
        let b = self
            .inner
            .service_builder(&service_name(name)?)
            .publish_subscribe::<M>()
            .max_publishers(1)
            .max_subscribers(1)
            .subscriber_max_buffer_size(MESSAGES_IN_FLIGHT)
            .subscriber_max_borrowed_samples(1)
            .history_size(0)
            .enable_safe_overflow(true);
        let factory = match mode {
            Mode::Create => b
                .create()
                .map_err(|e| Failure::new(e).context(format!("creating {name}")))?,
            Mode::Open => b
                .open()
                .map_err(|e| Failure::new(e).context(format!("opening {name}")))?,
        };
        Ok(MessageService { factory })
    }

    /// The control topic of one participant (orchestrator -> participant).
    pub(crate) fn control_service(
        &self,
        name: &str,
        mode: Mode,
    ) -> Result<MessageService<Command>, Error> {
        self.message_service(name, mode)
    }

    /// The status topic of one participant (participant -> orchestrator).
    pub(crate) fn status_service(
        &self,
        name: &str,
        mode: Mode,
    ) -> Result<MessageService<Status>, Error> {
        self.message_service(name, mode)
    }

    /// An event service; its listeners also hear [`DEAD_NODE_EVENT`] when a dead notifier's
    /// node is cleaned up.
    pub(crate) fn event_service(&self, name: &str, mode: Mode) -> Result<EventService, Error> {
        let b = self
            .inner
            .service_builder(&service_name(name)?)
            .event()
            .max_listeners(2)
            .max_notifiers(4)
            .notifier_dead_event(EventId::new(DEAD_NODE_EVENT));
        let factory = match mode {
            Mode::Create => b
                .create()
                .map_err(|e| Failure::new(e).context(format!("creating event {name}")))?,
            Mode::Open => b
                .open()
                .map_err(|e| Failure::new(e).context(format!("opening event {name}")))?,
        };
        Ok(EventService { factory })
    }
}

/// Backpressure policy of data publishers: retry, and give up (send fails) after
/// [`BACKPRESSURE_LIMIT`].
fn backpressure(info: &BackpressureInfo) -> BackpressureAction {
    if info.elapsed_time > BACKPRESSURE_LIMIT {
        BackpressureAction::DiscardDataAndFail
    } else {
        std::thread::sleep(Duration::from_micros(200));
        BackpressureAction::Retry
    }
}

impl<T: Payload> DataService<T> {
    /// The publisher, sized for `capacity` elements per sample: one loan at a time, and a full
    /// receive buffer is retried into (see [`backpressure`]).
    pub(crate) fn writer(&self, capacity: usize) -> Result<ArrayWriter<T>, Failure> {
        let publisher = self
            .factory
            .publisher_builder()
            .initial_max_slice_len(capacity.max(1))
            .max_loaned_samples(1)
            .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
            .set_backpressure_handler(backpressure)
            .create()
            .map_err(Failure::new)?;
        Ok(ArrayWriter { publisher })
    }

    /// The subscriber.
    pub(crate) fn reader(&self) -> Result<ArrayReader<T>, Failure> {
        let subscriber = self
            .factory
            .subscriber_builder()
            .create()
            .map_err(Failure::new)?;
        Ok(ArrayReader { subscriber })
    }
}

impl<M: Payload> MessageService<M> {
    /// The publisher (one loan at a time).
    pub(crate) fn writer(&self) -> Result<MessageWriter<M>, Failure> {
        let publisher = self
            .factory
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(Failure::new)?;
        Ok(MessageWriter { publisher })
    }

    /// The subscriber.
    pub(crate) fn reader(&self) -> Result<MessageReader<M>, Failure> {
        let subscriber = self
            .factory
            .subscriber_builder()
            .create()
            .map_err(Failure::new)?;
        Ok(MessageReader { subscriber })
    }

    /// The node of the topic's (first) publisher, once one exists.
    pub(crate) fn publisher_peer(&self) -> Option<PeerId> {
        let mut peer = None;
        self.factory.dynamic_config().list_publishers(|d| {
            peer = Some(PeerId(d.node_id));
            CallbackProgression::Stop
        });
        peer
    }
}

impl EventService {
    /// A notifier.
    pub(crate) fn notifier(&self) -> Result<Notifier, Failure> {
        let notifier = self
            .factory
            .notifier_builder()
            .create()
            .map_err(Failure::new)?;
        Ok(Notifier { notifier })
    }

    /// A listener.
    pub(crate) fn listener(&self) -> Result<Listener, Failure> {
        let listener = self
            .factory
            .listener_builder()
            .create()
            .map_err(Failure::new)?;
        Ok(Listener { listener })
    }
}
