// Native implicit step (twin of sandfish.stepper.ImplicitStepper.step) and a threaded batch.
//
// Per step of dt (s): ctrl row -> mj_forward (the plugin adds the granular Q to qfrc_passive and
// fills its composite D blocks) -> K = -dQ/dqvel from them, M (mj_fullM), servo Kp, Kv from the
// position actuators' bias parameters (zero for a servo at its force limit) plus joint
// stiffness and dof damping -> solve (M + dt (K + Kv) + dt^2 Kp) dv = dt qfrc_smooth
// - dt^2 Kp v by LU with partial pivoting -> v += dv, qacc = dv / dt, mj_integratePos, time += dt.

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "granular.h"

enum { SF_OK = 0, SF_CONSTRAINT = 1, SF_NONFINITE = 2, SF_SINGULAR = 3, SF_NOPLUGIN = 4,
       SF_NOMEM = 5 };

// Solve a x = b in place (a: n x n row-major, destroyed; b -> x). Returns 0, or 1 if singular.
static int lu_solve(double* a, double* b, int n) {
  for (int c = 0; c < n; c++) {
    int p = c;
    double best = fabs(a[n * c + c]);
    for (int r = c + 1; r < n; r++) {
      double v = fabs(a[n * r + c]);
      if (v > best) { best = v; p = r; }
    }
    if (!(best > 0.0)) return 1;
    if (p != c) {
      for (int j = 0; j < n; j++) {
        double t = a[n * c + j]; a[n * c + j] = a[n * p + j]; a[n * p + j] = t;
      }
      double t = b[c]; b[c] = b[p]; b[p] = t;
    }
    double inv = 1.0 / a[n * c + c];
    for (int r = c + 1; r < n; r++) {
      double f = a[n * r + c] * inv;
      if (f == 0.0) continue;
      double* rowr = a + n * r;
      const double* rowc = a + n * c;
      for (int j = c + 1; j < n; j++) rowr[j] -= f * rowc[j];
      b[r] -= f * b[c];
    }
  }
  for (int r = n - 1; r >= 0; r--) {
    double s = b[r];
    for (int j = r + 1; j < n; j++) s -= a[n * r + j] * b[j];
    b[r] = s / a[n * r + r];
  }
  return 0;
}

// Servo stiffness kp and damping kv per dof at d's state (after mj_forward).
static void servo_gains(const mjModel* m, const mjData* d, double* kp, double* kv) {
  for (int i = 0; i < m->nv; i++) { kp[i] = 0.0; kv[i] = m->dof_damping[i]; }
  for (int j = 0; j < m->njnt; j++)
    if (m->jnt_type[j] == mjJNT_HINGE || m->jnt_type[j] == mjJNT_SLIDE)
      kp[m->jnt_dofadr[j]] += m->jnt_stiffness[j];
  for (int a = 0; a < m->nu; a++) {
    if (m->actuator_trntype[a] != mjTRN_JOINT) continue;
    int dof = m->jnt_dofadr[m->actuator_trnid[2 * a]];
    double gear = m->actuator_gear[6 * a], f = d->actuator_force[a];
    int active = !m->actuator_forcelimited[a]
                 || (f > m->actuator_forcerange[2 * a] && f < m->actuator_forcerange[2 * a + 1]);
    if (!active) continue;
    kp[dof] += -m->actuator_biasprm[mjNBIAS * a + 1] * gear * gear;
    kv[dof] += -m->actuator_biasprm[mjNBIAS * a + 2] * gear * gear;
  }
}

// What the step needs of mj_forward: positions, M (no factorisation), velocities (the plugin
// runs in mj_passive), actuation, the constraint rows (none may be active) and qfrc_smooth.
// Sensors, energy and camera/light poses are left to the next mj_forward. With xfrc_applied in
// use, mj_fwdAcceleration projects it (and needs the factorised M).
static void forward(const mjModel* m, mjData* d) {
  mj_kinematics(m, d);
  mj_comPos(m, d);
  if (m->ntendon) mj_tendon(m, d);
  mj_makeM(m, d);
  mj_transmission(m, d);
  mj_collision(m, d);
  mj_makeConstraint(m, d);
  mj_fwdVelocity(m, d);
  mj_fwdActuation(m, d);
  int xfrc = 0;
  for (int i = 0; i < 6 * m->nbody && !xfrc; i++) xfrc = d->xfrc_applied[i] != 0.0;
  if (xfrc) {
    mj_factorM(m, d);
    mj_fwdAcceleration(m, d);
    return;
  }
  for (int i = 0; i < m->nv; i++)
    d->qfrc_smooth[i] = d->qfrc_passive[i] - d->qfrc_bias[i] + d->qfrc_applied[i]
                        + d->qfrc_actuator[i];
}

SF_API int sandfish_implicit_run(const mjModel* m, mjData* d, int nstep, double dt,
                                 const double* ctrl, double* last_q, int* failed_step) {
  int inst = sandfish_granular_instance(m);
  if (inst < 0) return SF_NOPLUGIN;
  sfGranular* g = sf_data(m, d, inst);
  int nv = m->nv, nu = m->nu;
  size_t nn = (size_t)nv * nv;
  double* work = malloc((2 * nn + 4 * nv) * sizeof(double));
  if (!work) return SF_NOMEM;
  double *mass = work, *k = work + nn, *kp = k + nn, *kv = kp + nv, *rhs = kv + nv;
  int status = SF_OK;
  for (int step = 0; step < nstep; step++) {
    if (ctrl) memcpy(d->ctrl, ctrl + (size_t)step * nu, nu * sizeof(double));
    g->want_k = 1;
    forward(m, d);
    g->want_k = 0;
    if (d->nefc) { status = SF_CONSTRAINT; *failed_step = step; break; }
    sf_stiffness(m, d, g, k);
    mj_fullM(m, d, mass);
    servo_gains(m, d, kp, kv);
    for (size_t i = 0; i < nn; i++) mass[i] += dt * k[i];
    for (int i = 0; i < nv; i++) {
      mass[(size_t)nv * i + i] += dt * kv[i] + dt * dt * kp[i];
      rhs[i] = dt * d->qfrc_smooth[i] - dt * dt * kp[i] * d->qvel[i];
    }
    int finite = 1;
    for (int i = 0; i < nv; i++) finite = finite && isfinite(rhs[i]);
    if (!finite) { status = SF_NONFINITE; *failed_step = step; break; }
    if (lu_solve(mass, rhs, nv)) { status = SF_SINGULAR; *failed_step = step; break; }
    for (int i = 0; i < nv; i++) {
      if (!isfinite(rhs[i])) finite = 0;
      d->qacc[i] = rhs[i] / dt;
      d->qvel[i] += rhs[i];
    }
    if (!finite) { status = SF_NONFINITE; *failed_step = step; break; }
    mj_integratePos(m, d->qpos, d->qvel, dt);
    d->time += dt;
    if (last_q) memcpy(last_q, g->qfrc, nv * sizeof(double));
  }
  free(work);
  return status;
}

// ---------------------------------------------------------------------------------------------
// threaded batch: independent (model, data) pairs, each with its own control rows

typedef struct {
  int n, nstep, next;
  double dt;
  const mjModel** m;
  mjData** d;
  const double** ctrl;
  int *status, *failed;
  pthread_mutex_t lock;
} sfBatch;

static void* batch_worker(void* arg) {
  sfBatch* b = arg;
  for (;;) {
    pthread_mutex_lock(&b->lock);
    int i = b->next++;
    pthread_mutex_unlock(&b->lock);
    if (i >= b->n) return NULL;
    b->status[i] = sandfish_implicit_run(b->m[i], b->d[i], b->nstep, b->dt,
                                         b->ctrl ? b->ctrl[i] : NULL, NULL, b->failed + i);
  }
}

// Run nstep implicit steps on each of n (m[i], d[i]) on nthread threads; status[i] as
// sandfish_implicit_run's return value. Returns 0, or -1 if a thread could not start.
SF_API int sandfish_implicit_batch(int n, const mjModel** m, mjData** d, int nstep, double dt,
                                   const double** ctrl, int nthread, int* status, int* failed) {
  sfBatch b = {n, nstep, 0, dt, m, d, ctrl, status, failed, PTHREAD_MUTEX_INITIALIZER};
  if (nthread < 1) nthread = 1;
  if (nthread > n) nthread = n;
  pthread_t* th = malloc(nthread * sizeof(pthread_t));
  if (!th) return -1;
  int started = 0, rc = 0;
  for (int t = 1; t < nthread; t++) {
    if (pthread_create(th + t, NULL, batch_worker, &b)) { rc = -1; break; }
    started = t;
  }
  batch_worker(&b);  // the calling thread works too
  for (int t = 1; t <= started; t++) pthread_join(th[t], NULL);
  free(th);
  return rc;
}
