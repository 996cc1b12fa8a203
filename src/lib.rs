//! VibratingValve: an FMI 2.0 Co-Simulation FMU of a vibrating proportional spool valve
//! (seed eq. 6, `MODEL.md`), and the analysis of its pressure pulsation spectrum.
//!
//! Modules, from the physics outwards:
//! - [`physics`]: the equations of `MODEL.md` section 2, the only module that knows hydraulics;
//! - [`solver`]: the embedded adaptive integrator (Dormand-Prince 5(4) and RODAS4);
//! - [`model`]: what a user sets, the built-in excitation, the ODE of a communication step;
//! - [`variables`]: the one declaration of every FMU variable;
//! - [`instance`]: the co-simulation instance and its FMI state machine, without C;
//! - [`fmi`]: the FMI 2.0 C API (exports and an importer), the only module with `unsafe`;
//! - [`model_description`]: the generated modelDescription.xml;
//! - [`package`]: the `.fmu` archive;
//! - [`analysis`] and [`demo`]: pulsation analysis, and cases run through the C API.
pub mod analysis;
pub mod demo;
pub mod fmi;
pub mod instance;
pub mod model;
pub mod model_description;
pub mod package;
pub mod physics;
pub mod solver;
pub mod study;
pub mod variables;
