//! The services of a run as zenoh key expressions, and the ports they hand out. A service is
//! its name (a valid key expression: `cosim/<run>/...`); a message topic's publisher token is
//! `<name>/publisher`. Nothing is created in advance: [`Mode`] only matters to shared memory.
//! Event services send nothing: every arrival wakes the receiving process
//! ([`super::ports::Listener`]).

use std::marker::PhantomData;
use std::sync::Arc;

use zenoh::Wait;
use zenoh::key_expr::KeyExpr;
use zenoh::qos::CongestionControl;

use super::node::{Node, PeerId, Shared};
use super::ports::{
    ArrayReader, ArrayWriter, Inbox, Listener, MessageReader, MessageWriter, Notifier,
};
use crate::transport::{Failure, MESSAGES_IN_FLIGHT, Mode, Payload};
use crate::{Command, Error, Status};

/// A per-step array topic.
pub(crate) struct DataService<T: Payload> {
    session: zenoh::Session,
    shared: Arc<Shared>,
    key: String,
    _t: PhantomData<fn() -> T>,
}

/// A topic of fixed-size messages.
pub(crate) struct MessageService<M: Payload> {
    session: zenoh::Session,
    shared: Arc<Shared>,
    key: String,
    _m: PhantomData<fn() -> M>,
}

/// An event topic: wake-ups.
pub(crate) struct EventService {
    shared: Arc<Shared>,
}

fn key(name: &str) -> Result<String, Error> {
    KeyExpr::try_from(name.to_string())
        .map(|k| k.to_string())
        .map_err(|e| Failure::zenoh(e.to_string()).context(format!("key expression '{name}'")))
}

fn failure(e: impl std::fmt::Display) -> Failure {
    Failure::zenoh(e.to_string())
}

/// A publisher with the protocol's QoS: reliable, blocking when the link is congested (never
/// dropping), and sent at once rather than batched (every sample is awaited by a peer).
fn publisher(
    session: &zenoh::Session,
    key: &str,
) -> Result<zenoh::pubsub::Publisher<'static>, Failure> {
    session
        .declare_publisher(key.to_string())
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(failure)
}

impl Node {
    /// A per-step array topic.
    pub(crate) fn data_service<T: Payload>(
        &self,
        name: &str,
        _mode: Mode,
    ) -> Result<DataService<T>, Error> {
        Ok(DataService {
            session: self.session.clone(),
            shared: self.shared.clone(),
            key: key(name)?,
            _t: PhantomData,
        })
    }

    fn message_service<M: Payload>(&self, name: &str) -> Result<MessageService<M>, Error> {
        Ok(MessageService {
            session: self.session.clone(),
            shared: self.shared.clone(),
            key: key(name)?,
            _m: PhantomData,
        })
    }

    /// The control topic of one participant (orchestrator -> participant).
    pub(crate) fn control_service(
        &self,
        name: &str,
        _mode: Mode,
    ) -> Result<MessageService<Command>, Error> {
        self.message_service(name)
    }

    /// The status topic of one participant (participant -> orchestrator).
    pub(crate) fn status_service(
        &self,
        name: &str,
        _mode: Mode,
    ) -> Result<MessageService<Status>, Error> {
        self.message_service(name)
    }

    /// An event topic.
    pub(crate) fn event_service(&self, name: &str, _mode: Mode) -> Result<EventService, Error> {
        key(name)?;
        Ok(EventService {
            shared: self.shared.clone(),
        })
    }
}

impl<T: Payload> DataService<T> {
    /// The publisher (`capacity` only sizes shared memory).
    pub(crate) fn writer(&self, _capacity: usize) -> Result<ArrayWriter<T>, Failure> {
        Ok(ArrayWriter::new(publisher(&self.session, &self.key)?))
    }

    /// The subscriber.
    pub(crate) fn reader(&self) -> Result<ArrayReader<T>, Failure> {
        let (inbox, subscriber) = subscribe(&self.session, &self.shared, &self.key, None)?;
        Ok(ArrayReader {
            key: self.key.clone(),
            inbox,
            _subscriber: subscriber,
            _t: PhantomData,
        })
    }
}

impl<M: Payload> MessageService<M> {
    fn token_key(&self) -> String {
        format!("{}/publisher", self.key)
    }

    /// The publisher, with its liveliness token.
    pub(crate) fn writer(&self) -> Result<MessageWriter<M>, Failure> {
        let token = self
            .session
            .liveliness()
            .declare_token(self.token_key())
            .wait()
            .map_err(failure)?;
        Ok(MessageWriter::new(
            publisher(&self.session, &self.key)?,
            token,
        ))
    }

    /// The subscriber; like shared memory's safe overflow, a reader
    /// [`MESSAGES_IN_FLIGHT`] behind loses the oldest, and the sender never blocks.
    pub(crate) fn reader(&self) -> Result<MessageReader<M>, Failure> {
        let (inbox, subscriber) = subscribe(
            &self.session,
            &self.shared,
            &self.key,
            Some(MESSAGES_IN_FLIGHT),
        )?;
        Ok(MessageReader {
            key: self.key.clone(),
            inbox,
            _subscriber: subscriber,
            _m: PhantomData,
        })
    }

    /// The topic's publisher, once its token has been seen.
    pub(crate) fn publisher_peer(&self) -> Option<PeerId> {
        let k = self.token_key();
        self.shared.is_alive(&k).then_some(PeerId(k))
    }
}

impl EventService {
    /// A notifier.
    pub(crate) fn notifier(&self) -> Result<Notifier, Failure> {
        Ok(Notifier)
    }

    /// A listener.
    pub(crate) fn listener(&self) -> Result<Listener, Failure> {
        Ok(Listener::new(self.shared.clone()))
    }
}

/// A subscriber on `key` whose callback keeps each payload in an inbox (at most `limit`) and
/// wakes this process's listeners.
fn subscribe(
    session: &zenoh::Session,
    shared: &Arc<Shared>,
    key: &str,
    limit: Option<usize>,
) -> Result<(Arc<Inbox>, zenoh::pubsub::Subscriber<()>), Failure> {
    let inbox = Inbox::new(limit);
    let (keep, wake) = (inbox.clone(), shared.clone());
    let subscriber = session
        .declare_subscriber(key.to_string())
        .callback(move |s| {
            keep.push(s.payload().to_bytes().into_owned());
            wake.arrival();
        })
        .wait()
        .map_err(failure)?;
    Ok((inbox, subscriber))
}
