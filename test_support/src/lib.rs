//! Test fixtures shared by the workspace's integration tests (a dev-dependency only): small third-party FMI 2.0
//! Co-Simulation FMUs written in C, compiled with gcc and zipped with their own `modelDescription.xml` by the one
//! builder in [`c_fmu`], a counting allocator ([`counting`]) and the processor time of a thread for cost ratios
//! ([`cpu_time`]). [`bad_fmu`] is the misbehaving CPG of the `--isolate` tests.
//!
//! Two models:
//! - [`Model::Linear`]: `x' = k*u` (exact Euler: `x = x0 + k*u*t`), `y = k*sin(omega*t)`, an Integer step
//!   counter, a Boolean `positive = y > 0`, a String parameter and a String output holding
//!   `fmuResourceLocation`.
//! - [`Model::Cpg`]: a "CPG-like" FMU with the eight joint outputs `hip_FL, hip_FR, hip_HL, hip_HR,
//!   knee_FL, knee_FR, knee_HL, knee_HR` in the chosen unit (deg or rad), see [`cpg_expected_deg`].
//!
//! Options make broken variants (wrong GUID in the XML, a missing symbol, doStep failing, NaN outputs...).
pub mod bad_fmu;
pub mod c_fmu;
pub mod counting;
pub mod cpu_time;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub use c_fmu::{CFmuParts, read_zip, write_zip};

/// Names of the eight joint outputs of the CPG-like model, in value-reference order 0..8.
pub const JOINTS: [&str; 8] = [
    "hip_FL", "hip_FR", "hip_HL", "hip_HR", "knee_FL", "knee_FR", "knee_HL", "knee_HR",
];

/// All fmi2 functions the C FMU exports (unless one is omitted).
pub const FMI2_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// Integer value reference reading the number of live instances of the binary (Linear model).
pub const LIVE_VR: u32 = 1;

/// Unit of the CPG-like model's joint outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AngleUnit {
    /// Degrees (`<BaseUnit rad="1" factor="0.017453292519943295"/>`).
    Deg,
    /// Radians (`<BaseUnit rad="1"/>`).
    Rad,
}

/// Which model the C FMU computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// The analytic test model (see the module docs).
    Linear,
    /// Eight sinusoidal joint outputs in the given unit.
    Cpg(AngleUnit),
}

/// How to build a C FMU. `Default` = a valid Linear FMU named `cfmu`.
#[derive(Debug, Clone)]
pub struct CFmuOptions {
    /// The model.
    pub model: Model,
    /// `modelIdentifier` and binary name.
    pub model_identifier: String,
    /// `fmiVersion` written into the XML.
    pub fmi_version: String,
    /// What the binary's `fmi2GetVersion()` returns.
    pub binary_version: String,
    /// GUID written into the XML; `None` = the one compiled into the binary.
    pub xml_guid: Option<String>,
    /// An fmi2 function made `static` (not exported).
    pub omit_symbol: Option<String>,
    /// doStep returns fmi2Error (with a logged message) once the communication point `t >= this`.
    pub fail_step_at: Option<f64>,
    /// doStep returns fmi2Fatal once the communication point `t >= this`.
    pub fatal_step_at: Option<f64>,
    /// doStep returns fmi2Warning (with a logged message) at the communication point nearest this.
    pub warn_step_at: Option<f64>,
    /// All Real outputs become NaN once `t >= this`.
    pub nan_after: Option<f64>,
    /// A variable left out of the XML (the CPG test for a missing joint output).
    pub omit_variable: Option<String>,
    /// Write `<ModelExchange>` instead of `<CoSimulation>`.
    pub model_exchange_only: bool,
    /// Put the binary into the archive.
    pub include_binary: bool,
    /// Put modelDescription.xml into the archive.
    pub include_model_description: bool,
    /// Break the XML (an end tag that does not match).
    pub malformed_xml: bool,
    /// Start value of the CPG's `amp_hip` parameter (deg).
    pub amp_hip_deg: f64,
}

impl Default for CFmuOptions {
    fn default() -> Self {
        CFmuOptions {
            model: Model::Linear,
            model_identifier: "cfmu".to_string(),
            fmi_version: "2.0".to_string(),
            binary_version: "2.0".to_string(),
            xml_guid: None,
            omit_symbol: None,
            fail_step_at: None,
            warn_step_at: None,
            fatal_step_at: None,
            nan_after: None,
            omit_variable: None,
            model_exchange_only: false,
            include_binary: true,
            include_model_description: true,
            malformed_xml: false,
            amp_hip_deg: 20.0,
        }
    }
}

impl CFmuOptions {
    /// A valid CPG-like FMU with outputs in `unit`.
    pub fn cpg(unit: AngleUnit) -> Self {
        CFmuOptions {
            model: Model::Cpg(unit),
            model_identifier: "cpglike".to_string(),
            ..CFmuOptions::default()
        }
    }
}

/// Analytic output of the CPG-like model, in degrees: joint `j` (0..8) at time `t` with the default
/// `amp_knee = 10`, `freq = 1` and the given `amp_hip`.
pub fn cpg_expected_deg(j: usize, t: f64, amp_hip: f64) -> f64 {
    let phase = 2.0 * std::f64::consts::PI * t + (j % 4) as f64 * std::f64::consts::FRAC_PI_2;
    if j < 4 {
        amp_hip * phase.sin()
    } else {
        10.0 * phase.cos()
    }
}

/// The GUID compiled into the binary for a model identifier.
pub fn guid_for(model_identifier: &str) -> String {
    format!(
        "{{8c4e810f-3df3-4a00-8276-176fa3c9f0{}}}",
        model_identifier.len() % 10
    )
}

struct Var {
    name: &'static str,
    ty: &'static str,
    vr: u32,
    causality: &'static str,
    variability: &'static str,
    initial: Option<&'static str>,
    start: Option<String>,
    unit: Option<&'static str>,
    extra: &'static str,
}

fn var(
    name: &'static str,
    ty: &'static str,
    vr: u32,
    causality: &'static str,
    variability: &'static str,
    initial: Option<&'static str>,
    start: Option<String>,
) -> Var {
    Var {
        name,
        ty,
        vr,
        causality,
        variability,
        initial,
        start,
        unit: None,
        extra: "",
    }
}

/// Variables, C code run at reset (start values), per step (`h`), and to compute outputs at time `t`.
struct ModelCode {
    vars: Vec<Var>,
    init: String,
    step: String,
    calc: String,
    /// Sets every Real output to NaN.
    nan: String,
}

fn model_code(o: &CFmuOptions) -> ModelCode {
    match o.model {
        Model::Linear => ModelCode {
            vars: vec![
                Var {
                    extra: " min=\"0\" max=\"100\"",
                    ..var("k", "Real", 0, "parameter", "fixed", Some("exact"), Some("2.0".into()))
                },
                var("u", "Real", 1, "input", "continuous", None, Some("0.5".into())),
                var("x", "Real", 2, "output", "continuous", Some("exact"), Some("1.0".into())),
                var("y", "Real", 3, "output", "continuous", Some("calculated"), None),
                Var {
                    unit: Some("rad/s"),
                    ..var(
                        "omega",
                        "Real",
                        4,
                        "parameter",
                        "tunable",
                        Some("exact"),
                        Some("6.283185307179586".into()),
                    )
                },
                var("steps", "Integer", 0, "output", "discrete", Some("calculated"), None),
                var(
                    "live_instances",
                    "Integer",
                    LIVE_VR,
                    "output",
                    "discrete",
                    Some("calculated"),
                    None,
                ),
                var("positive", "Boolean", 0, "output", "discrete", Some("calculated"), None),
                var("label", "String", 0, "parameter", "fixed", Some("exact"), Some("hello".into())),
                var("resource_uri", "String", 1, "output", "discrete", Some("calculated"), None),
            ],
            init: "m->r[0] = 2.0; m->r[1] = 0.5; m->r[2] = 1.0; m->r[3] = 0.0; \
                   m->r[4] = 6.283185307179586; m->i[0] = 0; m->b[0] = 0; \
                   strcpy(m->s[0], \"hello\"); snprintf(m->s[1], sizeof m->s[1], \"%s\", c->resources);"
                .to_string(),
            step: "m->r[2] += m->r[0] * m->r[1] * h; m->i[0] += 1;".to_string(),
            calc: "m->r[3] = m->r[0] * sin(m->r[4] * t); m->b[0] = m->r[3] > 0.0;".to_string(),
            nan: "m->r[2] = NAN; m->r[3] = NAN;".to_string(),
        },
        Model::Cpg(unit) => {
            let (unit_name, scale) = match unit {
                AngleUnit::Deg => ("deg", "1.0"),
                AngleUnit::Rad => ("rad", "0.017453292519943295"),
            };
            let mut vars: Vec<Var> = JOINTS
                .iter()
                .enumerate()
                .map(|(j, name)| Var {
                    unit: Some(unit_name),
                    ..var(name, "Real", j as u32, "output", "continuous", Some("calculated"), None)
                })
                .collect();
            for (name, vr, start) in [
                ("amp_hip", 8, o.amp_hip_deg),
                ("amp_knee", 9, 10.0),
            ] {
                vars.push(Var {
                    unit: Some("deg"),
                    extra: " min=\"0\" max=\"90\"",
                    ..var(name, "Real", vr, "parameter", "tunable", Some("exact"), Some(format!("{start:?}")))
                });
            }
            vars.push(Var {
                unit: Some("Hz"),
                ..var("freq", "Real", 10, "parameter", "tunable", Some("exact"), Some("1.0".into()))
            });
            ModelCode {
                vars,
                init: format!("m->r[8] = {:?}; m->r[9] = 10.0; m->r[10] = 1.0;", o.amp_hip_deg),
                step: String::new(),
                calc: format!(
                    "for (int j = 0; j < 4; ++j) {{ double ph = 2.0 * M_PI * m->r[10] * t + j * M_PI / 2.0; \
                     m->r[j] = {scale} * m->r[8] * sin(ph); m->r[4 + j] = {scale} * m->r[9] * cos(ph); }}"
                ),
                nan: "for (int j = 0; j < 8; ++j) m->r[j] = NAN;".to_string(),
            }
        }
    }
}

const C_TEMPLATE: &str = r#"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef int fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
  fmi2CallbackLogger logger;
  void *(*allocateMemory)(size_t, size_t);
  void (*freeMemory)(void *);
  void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
  fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define NR 16
#define NI 4
#define NB 4
#define NS 4
typedef struct {
  double time;
  double r[NR];
  int i[NI];
  int b[NB];
  char s[NS][512];
} Model;

/* Number of live instances of this binary: lets tests check fmi2FreeInstance is called exactly once. */
static int g_live = 0;

typedef struct {
  Model m;
  fmi2CallbackFunctions cb;
  char name[256];
  char resources[4096];
  int mode; /* 0 instantiated, 1 initialization, 2 stepping, 3 terminated, 4 error */
  int stop_defined;
  double stop;
} Comp;

#define LOG(c, status, ...) \
  do { if ((c)->cb.logger) (c)->cb.logger((c)->cb.componentEnvironment, (c)->name, status, "logStatusError", __VA_ARGS__); } while (0)

static void set_start(Comp *c) {
  Model *m = &c->m;
  memset(m, 0, sizeof *m);
  INIT_CODE
}

static void calc(Comp *c) {
  Model *m = &c->m;
  double t = m->time;
  CALC_CODE
  if (NAN_AFTER >= 0.0 && t >= NAN_AFTER) {
    NAN_CODE
  }
}

VIS_fmi2GetTypesPlatform const char *fmi2GetTypesPlatform(void) { return "default"; }
VIS_fmi2GetVersion const char *fmi2GetVersion(void) { return BINARY_VERSION; }

VIS_fmi2SetDebugLogging fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
  (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}

VIS_fmi2Instantiate fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                                const fmi2CallbackFunctions *f, fmi2Boolean visible, fmi2Boolean loggingOn) {
  (void)visible; (void)loggingOn;
  if (!f || !f->logger || !name || !guid) return NULL;
  if (strcmp(guid, GUID) != 0) {
    f->logger(f->componentEnvironment, name, fmi2Error, "logStatusError",
              "wrong GUID \"%s\", this binary is \"%s\"", guid, GUID);
    return NULL;
  }
  if (type != fmi2CoSimulation) {
    f->logger(f->componentEnvironment, name, fmi2Error, "logStatusError", "only Co-Simulation is supported");
    return NULL;
  }
  Comp *c = calloc(1, sizeof *c);
  if (!c) return NULL;
  c->cb = *f;
  snprintf(c->name, sizeof c->name, "%s", name);
  snprintf(c->resources, sizeof c->resources, "%s", res ? res : "");
  set_start(c);
  __atomic_add_fetch(&g_live, 1, __ATOMIC_SEQ_CST);
  return c;
}

VIS_fmi2FreeInstance void fmi2FreeInstance(fmi2Component c) {
  if (c) __atomic_sub_fetch(&g_live, 1, __ATOMIC_SEQ_CST);
  free(c);
}

VIS_fmi2SetupExperiment fmi2Status fmi2SetupExperiment(fmi2Component c_, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
  Comp *c = c_; (void)tolDef; (void)tol;
  c->m.time = start; c->stop_defined = stopDef; c->stop = stop;
  return fmi2OK;
}

VIS_fmi2EnterInitializationMode fmi2Status fmi2EnterInitializationMode(fmi2Component c_) {
  Comp *c = c_;
  if (c->mode != 0) { LOG(c, fmi2Error, "fmi2EnterInitializationMode in mode %d", c->mode); return fmi2Error; }
  c->mode = 1; return fmi2OK;
}

VIS_fmi2ExitInitializationMode fmi2Status fmi2ExitInitializationMode(fmi2Component c_) {
  Comp *c = c_;
  if (c->mode != 1) { LOG(c, fmi2Error, "fmi2ExitInitializationMode in mode %d", c->mode); return fmi2Error; }
  calc(c); c->mode = 2; return fmi2OK;
}

VIS_fmi2Terminate fmi2Status fmi2Terminate(fmi2Component c_) { Comp *c = c_; c->mode = 3; return fmi2OK; }
VIS_fmi2Reset fmi2Status fmi2Reset(fmi2Component c_) { Comp *c = c_; set_start(c); c->mode = 0; return fmi2OK; }

#define CHECK_VR(vr, n, what) \
  if ((vr) >= (n)) { LOG(c, fmi2Error, "%s: unknown value reference %u", what, (unsigned)(vr)); return fmi2Error; }

VIS_fmi2GetReal fmi2Status fmi2GetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
  Comp *c = c_;
  if (c->mode >= 1) calc(c);
  for (size_t k = 0; k < n; ++k) { CHECK_VR(vr[k], NR, "fmi2GetReal"); v[k] = c->m.r[vr[k]]; }
  return fmi2OK;
}
VIS_fmi2GetInteger fmi2Status fmi2GetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
  Comp *c = c_;
  for (size_t k = 0; k < n; ++k) {
    CHECK_VR(vr[k], NI, "fmi2GetInteger");
    v[k] = vr[k] == LIVE_VR ? __atomic_load_n(&g_live, __ATOMIC_SEQ_CST) : c->m.i[vr[k]];
  }
  return fmi2OK;
}
VIS_fmi2GetBoolean fmi2Status fmi2GetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
  Comp *c = c_;
  if (c->mode >= 1) calc(c);
  for (size_t k = 0; k < n; ++k) { CHECK_VR(vr[k], NB, "fmi2GetBoolean"); v[k] = c->m.b[vr[k]]; }
  return fmi2OK;
}
VIS_fmi2GetString fmi2Status fmi2GetString(fmi2Component c_, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
  Comp *c = c_;
  for (size_t k = 0; k < n; ++k) { CHECK_VR(vr[k], NS, "fmi2GetString"); v[k] = c->m.s[vr[k]]; }
  return fmi2OK;
}
VIS_fmi2SetReal fmi2Status fmi2SetReal(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
  Comp *c = c_;
  for (size_t k = 0; k < n; ++k) { CHECK_VR(vr[k], NR, "fmi2SetReal"); c->m.r[vr[k]] = v[k]; }
  return fmi2OK;
}
VIS_fmi2SetInteger fmi2Status fmi2SetInteger(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
  Comp *c = c_;
  for (size_t k = 0; k < n; ++k) { CHECK_VR(vr[k], NI, "fmi2SetInteger"); c->m.i[vr[k]] = v[k]; }
  return fmi2OK;
}
VIS_fmi2SetBoolean fmi2Status fmi2SetBoolean(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
  Comp *c = c_;
  for (size_t k = 0; k < n; ++k) { CHECK_VR(vr[k], NB, "fmi2SetBoolean"); c->m.b[vr[k]] = v[k] != 0; }
  return fmi2OK;
}
VIS_fmi2SetString fmi2Status fmi2SetString(fmi2Component c_, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
  Comp *c = c_;
  for (size_t k = 0; k < n; ++k) {
    CHECK_VR(vr[k], NS, "fmi2SetString");
    snprintf(c->m.s[vr[k]], sizeof c->m.s[vr[k]], "%s", v[k] ? v[k] : "");
  }
  return fmi2OK;
}

VIS_fmi2GetFMUstate fmi2Status fmi2GetFMUstate(fmi2Component c_, fmi2FMUstate *s) {
  Comp *c = c_;
  if (!*s) { *s = malloc(sizeof(Model)); if (!*s) return fmi2Error; }
  memcpy(*s, &c->m, sizeof(Model));
  return fmi2OK;
}
VIS_fmi2SetFMUstate fmi2Status fmi2SetFMUstate(fmi2Component c_, fmi2FMUstate s) {
  Comp *c = c_;
  if (!s) { LOG(c, fmi2Error, "fmi2SetFMUstate: NULL state"); return fmi2Error; }
  memcpy(&c->m, s, sizeof(Model));
  return fmi2OK;
}
VIS_fmi2FreeFMUstate fmi2Status fmi2FreeFMUstate(fmi2Component c_, fmi2FMUstate *s) {
  (void)c_; if (s) { free(*s); *s = NULL; } return fmi2OK;
}
#define MAGIC "CFMUSTAT"
VIS_fmi2SerializedFMUstateSize fmi2Status fmi2SerializedFMUstateSize(fmi2Component c_, fmi2FMUstate s, size_t *size) {
  (void)c_; (void)s; *size = 8 + sizeof(Model); return fmi2OK;
}
VIS_fmi2SerializeFMUstate fmi2Status fmi2SerializeFMUstate(fmi2Component c_, fmi2FMUstate s, fmi2Byte b[], size_t size) {
  Comp *c = c_;
  if (size != 8 + sizeof(Model)) { LOG(c, fmi2Error, "fmi2SerializeFMUstate: buffer of %zu bytes", size); return fmi2Error; }
  memcpy(b, MAGIC, 8); memcpy(b + 8, s, sizeof(Model));
  return fmi2OK;
}
VIS_fmi2DeSerializeFMUstate fmi2Status fmi2DeSerializeFMUstate(fmi2Component c_, const fmi2Byte b[], size_t size, fmi2FMUstate *s) {
  Comp *c = c_;
  if (size != 8 + sizeof(Model) || memcmp(b, MAGIC, 8) != 0) {
    LOG(c, fmi2Error, "fmi2DeSerializeFMUstate: %zu bytes are not a state of this FMU", size);
    return fmi2Error;
  }
  if (!*s) { *s = malloc(sizeof(Model)); if (!*s) return fmi2Error; }
  memcpy(*s, b + 8, sizeof(Model));
  return fmi2OK;
}

VIS_fmi2GetDirectionalDerivative fmi2Status fmi2GetDirectionalDerivative(fmi2Component c_, const fmi2ValueReference u[], size_t nu,
    const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real dv[]) {
  Comp *c = c_; (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)dv;
  LOG(c, fmi2Error, "fmi2GetDirectionalDerivative is not supported"); return fmi2Error;
}
VIS_fmi2SetRealInputDerivatives fmi2Status fmi2SetRealInputDerivatives(fmi2Component c_, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], const fmi2Real v[]) {
  Comp *c = c_; (void)vr; (void)n; (void)order; (void)v;
  LOG(c, fmi2Error, "fmi2SetRealInputDerivatives is not supported"); return fmi2Error;
}
VIS_fmi2GetRealOutputDerivatives fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c_, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], fmi2Real v[]) {
  Comp *c = c_; (void)vr; (void)n; (void)order; (void)v;
  LOG(c, fmi2Error, "fmi2GetRealOutputDerivatives is not supported"); return fmi2Error;
}

VIS_fmi2DoStep fmi2Status fmi2DoStep(fmi2Component c_, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
  Comp *c = c_; Model *m = &c->m; (void)noPrior;
  if (c->mode != 2) { LOG(c, fmi2Error, "fmi2DoStep called in mode %d (call fmi2ExitInitializationMode first)", c->mode); return fmi2Error; }
  if (fabs(t - m->time) > 1e-9 * (1.0 + fabs(t))) {
    LOG(c, fmi2Error, "fmi2DoStep: communication point %.17g differs from the FMU time %.17g", t, m->time);
    c->mode = 4; return fmi2Error;
  }
  if (!(h > 0.0)) { LOG(c, fmi2Error, "fmi2DoStep: step size %g must be > 0", h); c->mode = 4; return fmi2Error; }
  if (FAIL_STEP_AT >= 0.0 && t >= FAIL_STEP_AT) {
    LOG(c, fmi2Error, "injected failure in instance %s: doStep at t=%.3f s (100%% on purpose)", c->name, t);
    c->mode = 4; return fmi2Error;
  }
  if (FATAL_STEP_AT >= 0.0 && t >= FATAL_STEP_AT) {
    c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Fatal, "logStatusFatal",
                 "instance %s is corrupted beyond repair at t=%g", c->name, t);
    return fmi2Fatal;
  }
  fmi2Status status = fmi2OK;
  if (WARN_STEP_AT >= 0.0 && fabs(t - WARN_STEP_AT) < 0.5 * h) {
    c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Warning, "logStatusWarning",
                 "step at t=%g is suspicious but done", t);
    status = fmi2Warning;
  }
  STEP_CODE
  m->time = t + h;
  calc(c);
  return status;
}
VIS_fmi2CancelStep fmi2Status fmi2CancelStep(fmi2Component c_) { Comp *c = c_; LOG(c, fmi2Error, "no asynchronous steps"); return fmi2Error; }
VIS_fmi2GetStatus fmi2Status fmi2GetStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Status *v) { (void)c_; (void)s; (void)v; return fmi2Discard; }
VIS_fmi2GetRealStatus fmi2Status fmi2GetRealStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Real *v) {
  Comp *c = c_; (void)s; *v = c->m.time; return fmi2OK;
}
VIS_fmi2GetIntegerStatus fmi2Status fmi2GetIntegerStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Integer *v) { (void)c_; (void)s; (void)v; return fmi2Discard; }
VIS_fmi2GetBooleanStatus fmi2Status fmi2GetBooleanStatus(fmi2Component c_, const fmi2StatusKind s, fmi2Boolean *v) { (void)c_; (void)s; (void)v; return fmi2Discard; }
VIS_fmi2GetStringStatus fmi2Status fmi2GetStringStatus(fmi2Component c_, const fmi2StatusKind s, fmi2String *v) { (void)c_; (void)s; (void)v; return fmi2Discard; }
"#;

fn c_source(o: &CFmuOptions, code: &ModelCode) -> String {
    let mut head = String::new();
    for f in FMI2_FUNCTIONS {
        let vis = if o.omit_symbol.as_deref() == Some(f) {
            "static __attribute__((unused))"
        } else {
            "__attribute__((visibility(\"default\")))"
        };
        writeln!(head, "#define VIS_{f} {vis}").unwrap();
    }
    writeln!(head, "#define GUID \"{}\"", guid_for(&o.model_identifier)).unwrap();
    writeln!(
        head,
        "#define NAN_AFTER ({:?})",
        o.nan_after.unwrap_or(-1.0)
    )
    .unwrap();
    writeln!(
        head,
        "#define FAIL_STEP_AT ({:?})",
        o.fail_step_at.unwrap_or(-1.0)
    )
    .unwrap();
    writeln!(
        head,
        "#define WARN_STEP_AT ({:?})",
        o.warn_step_at.unwrap_or(-1.0)
    )
    .unwrap();
    writeln!(head, "#define LIVE_VR {LIVE_VR}").unwrap();
    writeln!(head, "#define BINARY_VERSION \"{}\"", o.binary_version).unwrap();
    writeln!(
        head,
        "#define FATAL_STEP_AT ({:?})",
        o.fatal_step_at.unwrap_or(-1.0)
    )
    .unwrap();
    writeln!(head, "#define NAN_CODE {}", code.nan).unwrap();
    writeln!(head, "#define INIT_CODE {}", code.init).unwrap();
    writeln!(head, "#define STEP_CODE {}", code.step).unwrap();
    writeln!(head, "#define CALC_CODE {}", code.calc).unwrap();
    head + C_TEMPLATE
}

/// The modelDescription.xml for these options.
pub fn model_description_xml(o: &CFmuOptions) -> String {
    let code = model_code(o);
    let vars: Vec<&Var> = code
        .vars
        .iter()
        .filter(|v| o.omit_variable.as_deref() != Some(v.name))
        .collect();
    let guid = o
        .xml_guid
        .clone()
        .unwrap_or_else(|| guid_for(&o.model_identifier));
    let mut x = String::new();
    writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#).unwrap();
    writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="{}" modelName="{}" guid="{guid}" description="C test FMU" generationTool="gaitfmu test fixture (gcc)" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        o.fmi_version, o.model_identifier
    )
    .unwrap();
    if o.model_exchange_only {
        writeln!(
            x,
            r#"  <ModelExchange modelIdentifier="{}"/>"#,
            o.model_identifier
        )
        .unwrap();
    } else {
        writeln!(
            x,
            r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"/>"#,
            o.model_identifier
        )
        .unwrap();
    }
    x.push_str(
        r#"  <UnitDefinitions>
    <Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="Hz"><BaseUnit s="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.001"/>
  <ModelVariables>
"#,
    );
    for v in &vars {
        write!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{}" causality="{}" variability="{}""#,
            v.name, v.vr, v.causality, v.variability
        )
        .unwrap();
        if let Some(i) = v.initial {
            write!(x, r#" initial="{i}""#).unwrap();
        }
        write!(x, "><{}", v.ty).unwrap();
        if let Some(u) = v.unit {
            write!(x, r#" unit="{u}""#).unwrap();
        }
        if let Some(s) = &v.start {
            write!(x, r#" start="{s}""#).unwrap();
        }
        writeln!(x, "{}/></ScalarVariable>", v.extra).unwrap();
    }
    if o.malformed_xml {
        x.push_str("  </ModelVariable>\n");
    } else {
        x.push_str("  </ModelVariables>\n");
    }
    x.push_str("  <ModelStructure>\n    <Outputs>\n");
    for (i, v) in vars.iter().enumerate() {
        if v.causality == "output" {
            writeln!(x, r#"      <Unknown index="{}"/>"#, i + 1).unwrap();
        }
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for (i, v) in vars.iter().enumerate() {
        if v.causality == "output" && v.initial == Some("calculated") {
            writeln!(x, r#"      <Unknown index="{}"/>"#, i + 1).unwrap();
        }
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// The parts of the C FMU described by `o`: its model description, its C source and the resource and
/// documentation files, each left out where `o` says so.
pub fn c_fmu_parts(o: &CFmuOptions) -> CFmuParts {
    CFmuParts {
        model_identifier: o.model_identifier.clone(),
        model_description: o
            .include_model_description
            .then(|| model_description_xml(o)),
        c_source: o.include_binary.then(|| c_source(o, &model_code(o))),
        extra_entries: vec![
            (
                "resources/info.txt".to_string(),
                b"C test FMU resources\n".to_vec(),
            ),
            (
                "documentation/index.html".to_string(),
                b"<html><body>test FMU</body></html>\n".to_vec(),
            ),
        ],
    }
}

/// The entries of a C FMU archive (before zipping), so tests can add hostile ones.
pub fn c_fmu_entries(dir: &Path, o: &CFmuOptions) -> Vec<(String, Vec<u8>)> {
    c_fmu_parts(o).entries(dir)
}

/// Builds the C FMU described by `o` in `dir` and returns the path of the `.fmu`.
pub fn build_c_fmu(dir: &Path, o: &CFmuOptions) -> PathBuf {
    c_fmu_parts(o).build(dir)
}

/// Every file and folder below `dir`, relative, sorted.
pub fn list_tree(dir: &Path) -> Vec<PathBuf> {
    fn walk(base: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            let p = e.path();
            out.push(p.strip_prefix(base).unwrap().to_path_buf());
            if e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
                walk(base, &p, out);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// The project's packaged CPG FMU (`target/fmu/cpg.fmu`); fails with instructions when it has not been built.
pub fn cpg_fmu_path() -> PathBuf {
    let path = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../target/fmu/cpg.fmu"
    ));
    assert!(
        path.is_file(),
        "{} is missing: run `cargo xtask fmu` first (./test.sh does)",
        path.display()
    );
    path
}
