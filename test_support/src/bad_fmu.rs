//! A third-party CPG FMU written in C for the `--isolate` tests: the optimizer's seven parameters and the
//! eight joint outputs (deg), `hip = O + sqrt(mu) sin(omega t + phase)`, `knee = K`. Built with `bad = true` it
//! misbehaves for some values of muFL once the step reaches t = 0.05 s: above [`CRASH_ABOVE`] fmi2DoStep
//! segfaults (a write through a bad pointer), below [`SLEEP_BELOW`] it never returns (sleeps). With `bad =
//! false` it is the same model without the traps.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::c_fmu::CFmuParts;

/// muFL above this crashes fmi2DoStep.
pub const CRASH_ABOVE: f64 = 3000.0;
/// muFL below this hangs fmi2DoStep.
pub const SLEEP_BELOW: f64 = 100.0;

/// (name, value reference, start, min, max) of the parameters (Table 1 bounds, like cpg.fmu's).
pub const PARAMS: [(&str, u32, f64, f64, f64); 7] = [
    ("muFL", 0, 225.0, 1e-4, 3600.0),
    ("OFL", 1, -5.0, -40.0, 20.0),
    ("muHL", 2, 225.0, 1e-4, 3600.0),
    ("OHL", 3, 5.0, -20.0, 40.0),
    ("omega_sw", 4, 6.0, 1.0, 12.0),
    ("KFL", 5, 30.0, -30.0, 127.0),
    ("KHL", 6, 30.0, 5.0, 127.0),
];
const OUTPUTS: [&str; 8] = [
    "hip_FL", "hip_FR", "hip_HL", "hip_HR", "knee_FL", "knee_FR", "knee_HL", "knee_HR",
];
const GUID: &str = "{5b7a1c2e-0f3d-4e55-9a61-0c1d2e3f4a5b}";

const C_SOURCE: &str = r#"
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
typedef void *C; typedef unsigned int VR; typedef int S;
typedef void (*Logger)(void *, const char *, int, const char *, const char *, ...);
typedef struct { Logger logger; void *alloc; void *free; void *step_finished; void *env; } Callbacks;
typedef struct { double p[7]; double t; Callbacks cb; } M;
static const double START[7] = {225.0, -5.0, 225.0, 5.0, 6.0, 30.0, 30.0};
#define EXPORT __attribute__((visibility("default")))
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT S fmi2SetDebugLogging(C c, int on, size_t n, const char *const cat[]) { (void)c; (void)on; (void)n; (void)cat; return 0; }
EXPORT C fmi2Instantiate(const char *name, int type, const char *guid, const char *res, const Callbacks *f, int vis, int log) {
  (void)name; (void)type; (void)guid; (void)res; (void)vis; (void)log;
  M *m = calloc(1, sizeof *m); if (!m) return NULL;
  memcpy(m->p, START, sizeof START); if (f) m->cb = *f; return m;
}
EXPORT void fmi2FreeInstance(C c) { free(c); }
EXPORT S fmi2SetupExperiment(C c, int td, double tol, double t0, int sd, double t1) {
  (void)td; (void)tol; (void)sd; (void)t1; ((M *)c)->t = t0; return 0;
}
EXPORT S fmi2EnterInitializationMode(C c) { (void)c; return 0; }
EXPORT S fmi2ExitInitializationMode(C c) { (void)c; return 0; }
EXPORT S fmi2Terminate(C c) { (void)c; return 0; }
EXPORT S fmi2Reset(C c) { M *m = c; memcpy(m->p, START, sizeof START); m->t = 0; return 0; }
static double out(M *m, VR vr) {
  int leg = (vr - 10) % 4;
  static const double phase[4] = {0.0, 3.14159265358979, 4.71238898038469, 1.5707963267949};
  int fore = leg < 2;
  if (vr < 14) {
    double mu = fore ? m->p[0] : m->p[2], o = fore ? m->p[1] : m->p[3];
    return o + sqrt(mu) * sin(m->p[4] * 0.5 * m->t + phase[leg]);
  }
  return fore ? m->p[5] : m->p[6];
}
EXPORT S fmi2GetReal(C c, const VR vr[], size_t n, double v[]) {
  M *m = c;
  for (size_t k = 0; k < n; ++k) {
    if (vr[k] < 7) v[k] = m->p[vr[k]];
    else if (vr[k] >= 10 && vr[k] < 18) v[k] = out(m, vr[k]);
    else return 3;
  }
  return 0;
}
EXPORT S fmi2SetReal(C c, const VR vr[], size_t n, const double v[]) {
  M *m = c;
  for (size_t k = 0; k < n; ++k) { if (vr[k] >= 7) return 3; m->p[vr[k]] = v[k]; }
  return 0;
}
EXPORT S fmi2DoStep(C c, double t, double h, int no_prior) {
  M *m = c; (void)no_prior;
  if (BAD && t >= 0.05 && m->p[0] > CRASH_ABOVE) { volatile int *p = (int *)8; *p = 1; }
  if (BAD && t >= 0.05 && m->p[0] < SLEEP_BELOW) { for (;;) sleep(1000); }
  m->t = t + h; return 0;
}
#define NOPE(sig) EXPORT S sig { return 3; }
NOPE(fmi2GetInteger(C c, const VR vr[], size_t n, int v[]))
NOPE(fmi2GetBoolean(C c, const VR vr[], size_t n, int v[]))
NOPE(fmi2GetString(C c, const VR vr[], size_t n, const char *v[]))
NOPE(fmi2SetInteger(C c, const VR vr[], size_t n, const int v[]))
NOPE(fmi2SetBoolean(C c, const VR vr[], size_t n, const int v[]))
NOPE(fmi2SetString(C c, const VR vr[], size_t n, const char *const v[]))
NOPE(fmi2GetFMUstate(C c, void **s))
NOPE(fmi2SetFMUstate(C c, void *s))
NOPE(fmi2FreeFMUstate(C c, void **s))
NOPE(fmi2SerializedFMUstateSize(C c, void *s, size_t *n))
NOPE(fmi2SerializeFMUstate(C c, void *s, char b[], size_t n))
NOPE(fmi2DeSerializeFMUstate(C c, const char b[], size_t n, void **s))
NOPE(fmi2GetDirectionalDerivative(C c, const VR a[], size_t na, const VR b[], size_t nb, const double d[], double e[]))
NOPE(fmi2SetRealInputDerivatives(C c, const VR vr[], size_t n, const int o[], const double v[]))
NOPE(fmi2GetRealOutputDerivatives(C c, const VR vr[], size_t n, const int o[], double v[]))
NOPE(fmi2CancelStep(C c))
NOPE(fmi2GetStatus(C c, int k, int *v))
NOPE(fmi2GetRealStatus(C c, int k, double *v))
NOPE(fmi2GetIntegerStatus(C c, int k, int *v))
NOPE(fmi2GetBooleanStatus(C c, int k, int *v))
NOPE(fmi2GetStringStatus(C c, int k, const char **v))
"#;

fn model_description() -> String {
    let mut x = String::new();
    writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="badcpg" guid="{GUID}" generationTool="gaitfmu test (gcc)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="badcpg" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions><Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit></UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>"#).unwrap();
    for (name, vr, start, min, max) in PARAMS {
        writeln!(x, r#"    <ScalarVariable name="{name}" valueReference="{vr}" causality="parameter" variability="tunable" initial="exact"><Real start="{start}" min="{min}" max="{max}"/></ScalarVariable>"#).unwrap();
    }
    for (i, name) in OUTPUTS.iter().enumerate() {
        writeln!(x, r#"    <ScalarVariable name="{name}" valueReference="{}" causality="output" variability="continuous"><Real unit="deg"/></ScalarVariable>"#, 10 + i).unwrap();
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    for i in 0..OUTPUTS.len() {
        writeln!(x, r#"      <Unknown index="{}"/>"#, PARAMS.len() + i + 1).unwrap();
    }
    x.push_str("    </Outputs>\n  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// Builds `dir/badcpg.fmu` (with the traps if `bad`) and returns its path.
pub fn build(dir: &Path, bad: bool) -> PathBuf {
    let head = format!(
        "#define BAD {}\n#define CRASH_ABOVE {CRASH_ABOVE:?}\n#define SLEEP_BELOW {SLEEP_BELOW:?}\n",
        bad as i32
    );
    CFmuParts {
        model_identifier: "badcpg".to_string(),
        model_description: Some(model_description()),
        c_source: Some(head + C_SOURCE),
        extra_entries: Vec::new(),
    }
    .build(dir)
}
