"""Compiled C stand-in FMUs for the tests whose point is the master's mathematics, not the
physics: a bare spacecraft rigid body (RK4 substeps of 1 ms; inputs torque, force; outputs
sc.q, sc.w, sc.r, sc.v; parameters sc.mass, sc.inertia, sc.q0, sc.w0 and discard_at, past which
fmi2DoStep answers fmi2Discard) and a feedthrough PD controller (parameters kp, kd). The real
NetPocket plant carries the net, rods and target, so no closed form holds for it; the stand-in
plant under the REAL AttitudeController in mode 0 (PD) gives one.

:func:`build_standins` compiles both once per test process (needs a C compiler; the tests that
use them skip with the reason where none exists) and returns the folder holding
``NetPocket.fmu`` and ``AttitudeController.fmu``.
"""

from __future__ import annotations

import atexit
import pathlib
import shutil
import subprocess
import tempfile
import zipfile

import fmpy
import pytest

CC = shutil.which("cc") or shutil.which("gcc")

MOCK_C = r"""/* Stand-in FMUs for the tests of netpocket_sim's master (not shipped).
   PLANT: spacecraft rigid body (RK4 substeps). CONTROLLER: PD, feedthrough. */
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "fmi2Functions.h"

#ifdef PLANT
#define NV 31
/* 0-2 torque, 3-5 force, 6-9 sc.q, 10-12 sc.w, 13-15 sc.r, 16-18 sc.v, 19 sc.mass,
   20-22 sc.inertia, 23-26 sc.q0, 27-29 sc.w0, 30 discard_at */
static const double START[NV] = {0,0,0, 0,0,0, 1,0,0,0, 0,0,0, 0,0,0, 0,0,0, 1210,
  4282,12736,14498, 1,0,0,0, 0,0,0, -1};
#else
#define NV 32
/* 0-3 q, 4-6 w, 7-9 r, 10-12 v, 13-15 torque_est, 16-18 torque, 19-21 force, 22-24 att_err_deg,
   25 att_err_angle_deg, 26-28 kp, 29-31 kd */
static const double START[NV] = {1,0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,0,0, 0,
  400,1200,1400, 800,2400,2800};
#endif

typedef struct { double x[NV]; double t; double last_ok; fmi2CallbackFunctions cb; char name[64]; } M;

static void logm(M* m, fmi2Status s, const char* msg) {
  if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, s, "logStatusError", msg);
}

fmi2Component fmi2Instantiate(fmi2String n, fmi2Type t, fmi2String g, fmi2String r,
  const fmi2CallbackFunctions* cb, fmi2Boolean v, fmi2Boolean l) {
  M* m = calloc(1, sizeof(M)); memcpy(m->x, START, sizeof(START)); m->cb = *cb;
  strncpy(m->name, n, 63); return m; }
void fmi2FreeInstance(fmi2Component c) { free(c); }
const char* fmi2GetTypesPlatform(void) { return "default"; }
const char* fmi2GetVersion(void) { return "2.0"; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean l, size_t n, const fmi2String x[]) { return fmi2OK; }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real tol, fmi2Real t0, fmi2Boolean b, fmi2Real t1) { ((M*)c)->t = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
#ifdef PLANT
  M* m = c; for (int i = 0; i < 4; i++) m->x[6+i] = m->x[23+i]; for (int i = 0; i < 3; i++) m->x[10+i] = m->x[27+i];
#endif
  return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { M* m = c; memcpy(m->x, START, sizeof(START)); return fmi2OK; }

#ifndef PLANT
static void control(M* m) {
  double* q = m->x; double s = q[0] < 0 ? -1 : 1; double ang = 0;
  for (int i = 0; i < 3; i++) {
    double qv = s * q[1+i];
    m->x[16+i] = -(m->x[26+i] * qv + m->x[29+i] * m->x[4+i]);
    m->x[19+i] = -(10.0 * m->x[7+i] + 100.0 * m->x[10+i]);
    m->x[22+i] = 2 * qv * 180 / M_PI; ang += qv*qv;
  }
  m->x[25] = 2 * asin(sqrt(ang)) * 180 / M_PI;
}
#endif

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
  M* m = c;
#ifndef PLANT
  control(m);
#endif
  for (size_t i = 0; i < n; i++) { if (vr[i] >= NV) { logm(m, fmi2Error, "bad vr"); return fmi2Error; } v[i] = m->x[vr[i]]; }
  return fmi2OK; }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
  M* m = c; for (size_t i = 0; i < n; i++) { if (vr[i] >= NV) return fmi2Error; m->x[vr[i]] = v[i]; } return fmi2OK; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* n) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate* s) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na, const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real r[]) { return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status* v) { return fmi2Error; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real* v) {
  if (k == fmi2LastSuccessfulTime) { *v = ((M*)c)->last_ok; return fmi2OK; } return fmi2Error; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer* v) { return fmi2Error; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean* v) { return fmi2Error; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String* v) { return fmi2Error; }

#ifdef PLANT
static void deriv(const double* x, const double* y, double* dy) {
  /* y: q0..q3, w0..w2, r0..r2, v0..v2 ; x: params/inputs */
  const double* q = y; const double* w = y+4; const double* J = x+20; double m = x[19];
  dy[0] = -0.5*(q[1]*w[0]+q[2]*w[1]+q[3]*w[2]);
  dy[1] = 0.5*(q[0]*w[0]+q[2]*w[2]-q[3]*w[1]);
  dy[2] = 0.5*(q[0]*w[1]+q[3]*w[0]-q[1]*w[2]);
  dy[3] = 0.5*(q[0]*w[2]+q[1]*w[1]-q[2]*w[0]);
  dy[4] = (x[0] - (J[2]-J[1])*w[1]*w[2]) / J[0];
  dy[5] = (x[1] - (J[0]-J[2])*w[2]*w[0]) / J[1];
  dy[6] = (x[2] - (J[1]-J[0])*w[0]*w[1]) / J[2];
  for (int i = 0; i < 3; i++) { dy[7+i] = y[10+i]; dy[10+i] = x[3+i]/m; }
}
#endif

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean nos) {
  M* m = c;
#ifdef PLANT
  if (m->x[30] >= 0 && t + h > m->x[30]) { m->last_ok = t; logm(m, fmi2Discard, "discard_at reached"); return fmi2Discard; }
  int ns = (int)ceil(h / 1e-3 - 1e-9); double dt = h / ns;
  for (int s = 0; s < ns; s++) {
    double y[13], k1[13], k2[13], k3[13], k4[13], yt[13];
    memcpy(y, m->x+6, 13*sizeof(double));
    deriv(m->x, y, k1); for (int i=0;i<13;i++) yt[i]=y[i]+0.5*dt*k1[i];
    deriv(m->x, yt, k2); for (int i=0;i<13;i++) yt[i]=y[i]+0.5*dt*k2[i];
    deriv(m->x, yt, k3); for (int i=0;i<13;i++) yt[i]=y[i]+dt*k3[i];
    deriv(m->x, yt, k4); for (int i=0;i<13;i++) y[i]+=dt/6*(k1[i]+2*k2[i]+2*k3[i]+k4[i]);
    double nq = sqrt(y[0]*y[0]+y[1]*y[1]+y[2]*y[2]+y[3]*y[3]); for (int i=0;i<4;i++) y[i]/=nq;
    memcpy(m->x+6, y, 13*sizeof(double));
  }
#endif
  m->t = t + h; m->last_ok = m->t; return fmi2OK; }
"""


def _var(name, vr, caus, var_="continuous", start=None, init=None):
    s = f' start="{start}"' if start is not None else ''
    i = f' initial="{init}"' if init else ''
    return f'<ScalarVariable name="{name}" valueReference="{vr}" causality="{caus}" variability="{var_}"{i}><Real{s}/></ScalarVariable>'
def _vec(base, n, vr0, caus, starts=None, **kw):
    return [_var(f"{base}[{i+1}]", vr0+i, caus, start=(starts[i] if starts else None), **kw) for i in range(n)]
def _build(name, plant, out, src, cdir):
    vs = []
    if plant:
        vs += _vec("torque", 3, 0, "input", [0]*3) + _vec("force", 3, 3, "input", [0]*3)
        for b, n, v0 in (("sc.q",4,6),("sc.w",3,10),("sc.r",3,13),("sc.v",3,16)):
            vs += _vec(b, n, v0, "output")
        vs.append(_var("sc.mass", 19, "parameter", "fixed", 1210))
        vs += _vec("sc.inertia", 3, 20, "parameter", [4282,12736,14498], var_="fixed")
        vs += _vec("sc.q0", 4, 23, "parameter", [1,0,0,0], var_="fixed")
        vs += _vec("sc.w0", 3, 27, "parameter", [0,0,0], var_="fixed")
        vs.append(_var("discard_at", 30, "parameter", "fixed", -1))
        outs = list(range(7, 20))
    else:
        vs += _vec("q", 4, 0, "input", [1,0,0,0]) + _vec("w",3,4,"input",[0]*3) + _vec("r",3,7,"input",[0]*3)
        vs += _vec("v",3,10,"input",[0]*3) + _vec("torque_est",3,13,"input",[0]*3)
        vs += _vec("torque",3,16,"output") + _vec("force",3,19,"output") + _vec("att_err_deg",3,22,"output")
        vs.append(_var("att_err_angle_deg",25,"output"))
        vs += _vec("kp",3,26,"parameter",[400,1200,1400],var_="fixed") + _vec("kd",3,29,"parameter",[800,2400,2800],var_="fixed")
        outs = list(range(17, 27))
    md = f'''<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{{mock-{name}}}" variableNamingConvention="structured">
<CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="true"/>
<DefaultExperiment startTime="0" stopTime="20" stepSize="0.01"/>
<ModelVariables>{"".join(vs)}</ModelVariables>
<ModelStructure><Outputs>{"".join(f'<Unknown index="{i}"/>' for i in outs)}</Outputs></ModelStructure>
</fmiModelDescription>'''
    so = str(out / f"{name}.so")
    subprocess.check_call([CC, "-O2", "-shared", "-fPIC", "-I", cdir] + (["-DPLANT"] if plant else []) + ["-o", so, src, "-lm"])
    with zipfile.ZipFile(out / f"{name}.fmu", "w") as z:
        z.writestr("modelDescription.xml", md)
        z.write(so, f"binaries/linux64/{name}.so")


_BUILT: pathlib.Path | None = None


def build_standins() -> pathlib.Path:
    """Compile the two stand-in FMUs (once per process) and return their folder.

    Calls ``pytest.skip`` with the reason when no C compiler is found.
    """
    global _BUILT
    if _BUILT is not None:
        return _BUILT
    if CC is None:
        pytest.skip("no C compiler (cc) to build the stand-in FMUs")
    out = pathlib.Path(tempfile.mkdtemp(prefix="netpocket_standin_"))
    atexit.register(shutil.rmtree, out, True)
    src = out / "mock.c"
    src.write_text(MOCK_C)
    cdir = str(pathlib.Path(fmpy.__file__).parent / "c-code")
    _build("NetPocket", True, out, str(src), cdir)
    _build("AttitudeController", False, out, str(src), cdir)
    _BUILT = out
    return out


@pytest.fixture(scope="session")
def stand_ins() -> pathlib.Path:
    """The folder of the compiled stand-in FMUs (see :func:`build_standins`)."""
    return build_standins()


@pytest.fixture(scope="session")
def standin_plant() -> pathlib.Path:
    """The stand-in rigid-body plant, ``NetPocket.fmu``."""
    return build_standins() / "NetPocket.fmu"
