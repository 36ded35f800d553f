//! A serial chain of revolute joints (STUB — being written).
#![allow(missing_docs, unused_variables)]
use super::SpecificForceDerivatives;
use nalgebra::{DMatrix, Matrix3, Matrix3xX, Vector3};

#[derive(Clone, Debug, PartialEq)]
pub struct ChainJoint {}
#[derive(Clone, Debug, PartialEq)]
pub struct ChainLink {}
#[derive(Clone, Debug, PartialEq)]
pub struct SerialChain {}
#[derive(Clone, Debug)]
pub struct ChainData {}

impl SerialChain {
    pub fn dof(&self) -> usize {
        todo!()
    }
    pub fn new_data(&self) -> ChainData {
        todo!()
    }
    pub fn gravity(&self) -> f64 {
        todo!()
    }
    pub fn mass_matrix(&self, d: &mut ChainData, q: &[f64], m: &mut DMatrix<f64>) {
        todo!()
    }
    pub fn inverse_dynamics(
        &self,
        d: &mut ChainData,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tau: &mut [f64],
    ) {
        todo!()
    }
    pub fn gravity_torque(&self, d: &mut ChainData, q: &[f64], g: &mut [f64]) {
        todo!()
    }
    pub fn coriolis_matrix(&self, d: &mut ChainData, q: &[f64], qd: &[f64], c: &mut DMatrix<f64>) {
        todo!()
    }
    pub fn inverse_dynamics_derivatives(
        &self,
        d: &mut ChainData,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        dq: &mut DMatrix<f64>,
        dqd: &mut DMatrix<f64>,
    ) {
        todo!()
    }
    pub fn potential_energy(&self, d: &mut ChainData, q: &[f64]) -> f64 {
        todo!()
    }
    pub fn tool_pose(&self, d: &mut ChainData, q: &[f64]) -> (Matrix3<f64>, Vector3<f64>) {
        todo!()
    }
    pub fn point_jacobian(
        &self,
        d: &mut ChainData,
        q: &[f64],
        r: &Vector3<f64>,
        j: &mut Matrix3xX<f64>,
    ) {
        todo!()
    }
    pub fn point_acceleration_bias(
        &self,
        d: &mut ChainData,
        q: &[f64],
        qd: &[f64],
        r: &Vector3<f64>,
    ) -> Vector3<f64> {
        todo!()
    }
    pub fn specific_force(
        &self,
        d: &mut ChainData,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        r: &Vector3<f64>,
        f: &mut Vector3<f64>,
        derivs: Option<SpecificForceDerivatives<'_>>,
    ) {
        todo!()
    }
}
