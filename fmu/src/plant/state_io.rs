//! The plant's state as bytes, for `fmi2GetFMUstate` and `fmi2SerializeFMUstate`: the whole
//! dynamic state in a fixed order, read back by a plant of the same parameters.

use std::sync::Arc;

use super::body::BodyState;
use super::linear_solver::Factorised;
use super::net_contact::ContactSummary;
use super::{
    IntervalPeaks, Jacobian, JacobianOrigin, MatrixParts, Plant, PlantState, SolverStats,
    StepOutputs,
};
use crate::capture::state_bytes::{StateReader, StateWriter};

/// Version of the byte layout of [`Plant::write_state`] (4: the interval peaks after the outputs).
pub const STATE_VERSION: u64 = 4;
impl Plant {
    /// Appends the whole dynamic state (time, net, bodies, inputs, contact memory, estimator,
    /// VTK progress, statistics, last outputs) to `w`.
    pub fn write_state(&self, w: &mut StateWriter) {
        w.u64(STATE_VERSION);
        w.u64(self.mesh.dof_count() as u64);
        write_dynamic(&self.state, w);
        self.estimator.write_state(w);
        w.u64(self.vtk.is_some() as u64);
        if let Some(v) = &self.vtk {
            v.write_state(w);
        }
        let st = &self.stats;
        for x in [
            st.steps,
            st.newton_iterations,
            st.factorisations,
            st.retries,
            st.last_iterations,
            st.rejected_iterations,
            st.rejected_factorisations,
        ] {
            w.u64(x);
        }
        w.f64(st.last_residual);
        let o = &self.outputs;
        w.vec3(&o.net_force_on_sc);
        w.vec3(&o.net_torque_on_sc);
        w.vec3(&o.contact_torque_true);
        w.f64(o.winch_tension);
        w.f64(o.face_force);
        o.contact.write_state(w);
        w.f64(self.peaks.contact_force);
        w.f64(self.peaks.face_force);
        // The origin of the reused Newton matrix (rebuilt on restore, bit for bit).
        w.u64(self.jacobian.is_some() as u64);
        if let Some(j) = &self.jacobian {
            write_dynamic(&j.origin.state, w);
            w.f64(j.origin.h);
            w.f64s(&j.origin.u);
            w.f64s(&j.origin.memory);
        }
    }

    /// Restores a state written by [`Self::write_state`] by a plant of the same parameters.
    /// On error the plant is unchanged.
    pub fn read_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut r = StateReader::new(bytes);
        let version = r.u64("version")?;
        if version != STATE_VERSION {
            return Err(format!(
                "FMU state version {version}, this plant writes {STATE_VERSION}"
            ));
        }
        let dofs = r.u64("net DOF count")? as usize;
        if dofs != self.mesh.dof_count() {
            return Err(format!(
                "FMU state has {dofs} net DOFs, this plant's mesh has {}",
                self.mesh.dof_count()
            ));
        }
        let points = self.contact.point_count() + 1;
        let state = read_dynamic(&mut r, dofs, points)?;
        let mut estimator = self.estimator.clone();
        estimator.read_state(&mut r)?;
        let has_vtk = r.u64("vtk flag")? != 0;
        let mut vtk = self.vtk.clone();
        match (&mut vtk, has_vtk) {
            (Some(v), true) => v.read_state(&mut r)?,
            (None, false) => {}
            _ => return Err("FMU state: VTK output setting differs from this plant's".into()),
        }
        let stats = SolverStats {
            steps: r.u64("stats")?,
            newton_iterations: r.u64("stats")?,
            factorisations: r.u64("stats")?,
            retries: r.u64("stats")?,
            last_iterations: r.u64("stats")?,
            rejected_iterations: r.u64("stats")?,
            rejected_factorisations: r.u64("stats")?,
            last_residual: r.f64("stats")?,
        };
        let outputs = StepOutputs {
            net_force_on_sc: r.vec3("outputs")?,
            net_torque_on_sc: r.vec3("outputs")?,
            contact_torque_true: r.vec3("outputs")?,
            winch_tension: r.f64("outputs")?,
            face_force: r.f64("outputs")?,
            contact: ContactSummary::read_state(&mut r)?,
        };
        let peaks = IntervalPeaks {
            contact_force: r.f64("interval peaks")?,
            face_force: r.f64("interval peaks")?,
        };
        let jacobian = if r.u64("newton matrix flag")? != 0 {
            let origin_state = read_dynamic(&mut r, dofs, points)?;
            let h = r.f64("newton matrix step")?;
            let n = self.unknowns();
            let u = r.f64s("newton matrix unknowns", n)?;
            let memory = r.f64s("newton matrix contact memory", points)?;
            if u.len() != n || memory.len() != points || h.is_nan() || h <= 0.0 {
                return Err("FMU state: newton matrix origin of the wrong size".into());
            }
            let mut parts = MatrixParts::default();
            self.evaluate(&origin_state, h, &u, &mut memory.clone(), Some(&mut parts));
            let factor = Arc::new(Factorised::assembled(
                n,
                &parts.assembly(&self.element_pattern),
                &self.symbolic,
            )?);
            Some(Jacobian {
                factor,
                origin: JacobianOrigin {
                    state: origin_state,
                    h,
                    u,
                    memory,
                },
            })
        } else {
            None
        };
        if r.remaining() != 0 {
            return Err(format!("FMU state: {} trailing bytes", r.remaining()));
        }
        self.state = state;
        self.estimator = estimator;
        self.vtk = vtk;
        self.stats = stats;
        self.outputs = outputs;
        self.peaks = peaks;
        self.jacobian = jacobian;
        Ok(())
    }
}

fn write_dynamic(s: &PlantState, w: &mut StateWriter) {
    w.f64(s.t);
    w.f64s(&s.x);
    w.f64s(&s.v);
    s.sc.write_state(w);
    s.target.write_state(w);
    w.vec3(&s.force);
    w.vec3(&s.torque);
    w.f64s(&s.contact_v0);
}

fn read_dynamic(r: &mut StateReader, dofs: usize, points: usize) -> Result<PlantState, String> {
    let t = r.f64("time")?;
    let x = r.f64s("net coordinates", dofs)?;
    let v = r.f64s("net velocities", dofs)?;
    if x.len() != dofs || v.len() != dofs {
        return Err("FMU state: net vectors of the wrong length".into());
    }
    let sc = BodyState::read_state(r, "spacecraft")?;
    let target = BodyState::read_state(r, "target")?;
    let force = r.vec3("force")?;
    let torque = r.vec3("torque")?;
    let contact_v0 = r.f64s("contact memory", points)?;
    if contact_v0.len() != points {
        return Err("FMU state: contact memory of the wrong length".into());
    }
    if !(t.is_finite() && x.iter().chain(&v).all(|z| z.is_finite())) {
        return Err("FMU state: non-finite time or net coordinates".into());
    }
    Ok(PlantState {
        t,
        x,
        v,
        sc,
        target,
        force,
        torque,
        contact_v0,
    })
}
