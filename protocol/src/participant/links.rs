//! The per-step arrays exchanged directly between the solvers, zero-copy: the interface (once),
//! the forces (dem -> fem) and the kinematics (fem -> dem). Each side gets one link type,
//! [`FemLink`] or [`DemLink`], that owns its ports and checks every received header.

use crate::participant::connection::Participant;
pub use crate::receipt::Pod;
use crate::receipt::{check_interface, check_sample};
use crate::transport::{ArrayReader, ArraySample, ArrayWriter, DataService, Mode, Payload};
use crate::{DataHeader, Error, Kinematics, Role, Triangle, Vec3};

/// Publisher of one array topic, sized for a fixed element count.
pub struct ArrayPublisher<T: Pod + Payload> {
    topic: &'static str,
    run_tag: u64,
    capacity: usize,
    writer: ArrayWriter<T>,
}

impl<T: Pod + Payload> ArrayPublisher<T> {
    fn new(
        topic: &'static str,
        run_tag: u64,
        service: &DataService<T>,
        capacity: usize,
    ) -> Result<Self, Error> {
        let writer = service
            .writer(capacity)
            .map_err(|e| e.context(format!("creating {topic} publisher")))?;
        Ok(ArrayPublisher {
            topic,
            run_tag,
            capacity,
            writer,
        })
    }

    /// Publishes `count` elements for `step` at `time`. `fill` writes them straight into shared
    /// memory; it must write every element (the slice holds whatever the chunk held before).
    pub fn publish(
        &self,
        step: u64,
        time: f64,
        count: usize,
        fill: impl FnOnce(&mut [T]),
    ) -> Result<(), Error> {
        if count > self.capacity {
            return Err(Error::Capacity {
                topic: self.topic,
                count,
                capacity: self.capacity,
            });
        }
        let mut sample = self
            .writer
            .loan(count)
            .map_err(|e| e.context(format!("loaning {} sample", self.topic)))?;
        *sample.header_mut() = DataHeader {
            run_tag: self.run_tag,
            step,
            time,
            count: count as u64,
        };
        // Written in place: the elements are the transport's memory, not a copy.
        fill(sample.payload_mut());
        sample
            .send()
            .map_err(|e| e.context(format!("sending {} for step {step}", self.topic)))?;
        Ok(())
    }
}

/// A received array; the payload stays in shared memory until this is dropped.
pub struct Received<T: Pod + Payload> {
    sample: ArraySample<T>,
}

impl<T: Pod + Payload> Received<T> {
    /// The elements.
    pub fn data(&self) -> &[T] {
        self.sample.payload()
    }
    /// The header.
    pub fn header(&self) -> &DataHeader {
        self.sample.header()
    }
}

/// Subscriber of one array topic; every received sample's header is checked.
pub struct ArraySubscriber<T: Pod + Payload> {
    topic: &'static str,
    from: Role,
    run_tag: u64,
    reader: ArrayReader<T>,
}

impl<T: Pod + Payload> ArraySubscriber<T> {
    fn new(
        topic: &'static str,
        from: Role,
        run_tag: u64,
        service: &DataService<T>,
    ) -> Result<Self, Error> {
        let reader = service
            .reader()
            .map_err(|e| e.context(format!("creating {topic} subscriber")))?;
        Ok(ArraySubscriber {
            topic,
            from,
            run_tag,
            reader,
        })
    }

    /// Takes the next sample, which must be tagged `step` and hold `expected` elements (when
    /// given): anything else (no sample, another step, another run, a wrong count, a non-finite
    /// value) is an error naming the sender ([`check_sample`]).
    pub fn take(&self, step: u64, expected: Option<usize>) -> Result<Received<T>, Error> {
        self.try_take(step, expected)?.ok_or(Error::Missing {
            topic: self.topic,
            from: self.from,
            step,
        })
    }

    /// [`ArraySubscriber::take`], except that no sample yet is `None` (the peer has not
    /// published it yet), not an error.
    pub fn try_take(
        &self,
        step: u64,
        expected: Option<usize>,
    ) -> Result<Option<Received<T>>, Error> {
        let Some(sample) = self
            .reader
            .receive()
            .map_err(|e| e.context(format!("receiving {}", self.topic)))?
        else {
            return Ok(None);
        };
        check_sample(
            self.topic,
            self.from,
            self.run_tag,
            step,
            expected,
            sample.header(),
            sample.payload(),
        )?;
        Ok(Some(Received { sample }))
    }
}

/// The FEM interface as the DEM receives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Interface {
    /// Reference coordinates of the interface nodes (m, global frame).
    pub nodes: Vec<[f64; 3]>,
    /// Triangles as indices into `nodes`, counter-clockwise seen from outside the FEM body.
    pub triangles: Vec<[u32; 3]>,
}

/// Services shared by both links.
struct DataServices {
    nodes: DataService<Vec3>,
    triangles: DataService<Triangle>,
    forces: DataService<Vec3>,
    kinematics: DataService<Kinematics>,
}

impl DataServices {
    fn open(p: &Participant) -> Result<Self, Error> {
        let run = p.run();
        let node = p.node();
        Ok(DataServices {
            nodes: node.data_service(&run.interface_nodes(), Mode::Open)?,
            triangles: node.data_service(&run.interface_triangles(), Mode::Open)?,
            forces: node.data_service(&run.forces(), Mode::Open)?,
            kinematics: node.data_service(&run.kinematics(), Mode::Open)?,
        })
    }
}

/// The FEM side's data ports.
pub struct FemLink {
    run_tag: u64,
    services: DataServices,
    forces: ArraySubscriber<Vec3>,
    kinematics: Option<ArrayPublisher<Kinematics>>,
    interface: Option<(ArrayPublisher<Vec3>, ArrayPublisher<Triangle>)>,
    n_nodes: usize,
}

impl FemLink {
    /// Opens the data services and subscribes to the forces (before Hello, so that the DEM's
    /// first forces can never be dropped for want of a subscriber).
    pub fn new(p: &Participant) -> Result<Self, Error> {
        let services = DataServices::open(p)?;
        let forces = ArraySubscriber::new("forces", Role::Dem, p.run_tag(), &services.forces)?;
        Ok(FemLink {
            run_tag: p.run_tag(),
            services,
            forces,
            kinematics: None,
            interface: None,
            n_nodes: 0,
        })
    }

    /// Publishes the interface (once, during setup) and sizes the kinematics publisher for it.
    pub fn publish_interface(
        &mut self,
        nodes: &[[f64; 3]],
        triangles: &[[u32; 3]],
    ) -> Result<(), Error> {
        check_interface(nodes, triangles)?;
        let np = ArrayPublisher::new(
            "interface nodes",
            self.run_tag,
            &self.services.nodes,
            nodes.len(),
        )?;
        let tp = ArrayPublisher::new(
            "interface triangles",
            self.run_tag,
            &self.services.triangles,
            triangles.len(),
        )?;
        np.publish(0, 0.0, nodes.len(), |out| {
            Vec3::as_arrays_mut(out).copy_from_slice(nodes)
        })?;
        tp.publish(0, 0.0, triangles.len(), |out| {
            for (o, t) in out.iter_mut().zip(triangles) {
                o.nodes = *t;
            }
        })?;
        self.interface = Some((np, tp));
        self.kinematics = Some(ArrayPublisher::new(
            "kinematics",
            self.run_tag,
            &self.services.kinematics,
            nodes.len(),
        )?);
        self.n_nodes = nodes.len();
        Ok(())
    }

    /// Number of interface nodes published.
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }

    /// Publishes the kinematics x_k, v_k tagged `step` = k at `time` = t_k.
    pub fn publish_kinematics(
        &self,
        step: u64,
        time: f64,
        fill: impl FnOnce(&mut [Kinematics]),
    ) -> Result<(), Error> {
        let p = self
            .kinematics
            .as_ref()
            .ok_or_else(|| Error::Protocol("kinematics published before the interface".into()))?;
        p.publish(step, time, self.n_nodes, fill)
    }

    /// Takes the forces computed by DEM step `step`.
    pub fn receive_forces(&self, step: u64) -> Result<Received<Vec3>, Error> {
        self.forces.take(step, Some(self.n_nodes))
    }

    /// [`FemLink::receive_forces`], or `None` while the DEM has not published them yet.
    pub fn try_receive_forces(&self, step: u64) -> Result<Option<Received<Vec3>>, Error> {
        self.forces.try_take(step, Some(self.n_nodes))
    }
}

/// The DEM side's data ports.
pub struct DemLink {
    run_tag: u64,
    services: DataServices,
    nodes: ArraySubscriber<Vec3>,
    triangles: ArraySubscriber<Triangle>,
    kinematics: ArraySubscriber<Kinematics>,
    forces: Option<ArrayPublisher<Vec3>>,
    n_nodes: usize,
}

impl DemLink {
    /// Opens the data services and subscribes to the interface and the kinematics (before Hello).
    pub fn new(p: &Participant) -> Result<Self, Error> {
        let services = DataServices::open(p)?;
        let tag = p.run_tag();
        Ok(DemLink {
            run_tag: tag,
            nodes: ArraySubscriber::new("interface nodes", Role::Fem, tag, &services.nodes)?,
            triangles: ArraySubscriber::new(
                "interface triangles",
                Role::Fem,
                tag,
                &services.triangles,
            )?,
            kinematics: ArraySubscriber::new("kinematics", Role::Fem, tag, &services.kinematics)?,
            services,
            forces: None,
            n_nodes: 0,
        })
    }

    /// Takes the interface the FEM published during its setup (the orchestrator sets the FEM up
    /// first, so it is there) and sizes the forces publisher for it.
    pub fn receive_interface(&mut self) -> Result<Interface, Error> {
        let nodes: Vec<[f64; 3]> = Vec3::as_arrays(self.nodes.take(0, None)?.data()).to_vec();
        let triangles: Vec<[u32; 3]> = self
            .triangles
            .take(0, None)?
            .data()
            .iter()
            .map(|t| t.nodes)
            .collect();
        check_interface(&nodes, &triangles)?;
        self.forces = Some(ArrayPublisher::new(
            "forces",
            self.run_tag,
            &self.services.forces,
            nodes.len(),
        )?);
        self.n_nodes = nodes.len();
        Ok(Interface { nodes, triangles })
    }

    /// Takes the kinematics x_k tagged `step` = k.
    pub fn receive_kinematics(&self, step: u64) -> Result<Received<Kinematics>, Error> {
        self.kinematics.take(step, Some(self.n_nodes))
    }

    /// [`DemLink::receive_kinematics`], or `None` while the FEM has not published them yet.
    pub fn try_receive_kinematics(&self, step: u64) -> Result<Option<Received<Kinematics>>, Error> {
        self.kinematics.try_take(step, Some(self.n_nodes))
    }

    /// Publishes the forces of DEM step `step` (one per interface node, N, on the FEM nodes).
    pub fn publish_forces(
        &self,
        step: u64,
        time: f64,
        fill: impl FnOnce(&mut [Vec3]),
    ) -> Result<(), Error> {
        let p = self.forces.as_ref().ok_or_else(|| {
            Error::Protocol("forces published before the interface was received".into())
        })?;
        p.publish(step, time, self.n_nodes, fill)
    }
}
