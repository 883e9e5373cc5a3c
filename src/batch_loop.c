// The batch engine's control periods in C for the shipped classical autopilot: pid_depth on the
// stern plane, heading_pd on the rudder and speed_pi on the thrust (controllers/composite.py's
// CompositeBatch of PidDepthBatch, HeadingPdBatch and SpeedPiBatch), on the 6-DOF plant with ideal
// sensors. auv_env/runs/native_loop.py calls it for a stretch of periods inside one chunk of the
// engine's logs; everything else about a batch (inputs, chunks, files, failures) stays in Python.
//
// For each active run and each period k of the stretch, in the order of auv_env/runs/engine.py's
// _Batch.run: the measurement from the run's state-table row (plus its noise sample), the three
// controllers' step (a role steps where k is a multiple of its sample count, else holds its last
// command and signals), the period's log rows (the state, the command, the references, the
// disturbance, the signals, the hydrodynamic parts and the env.* signals), then the period by
// auv_advance_rows (one run) with the command and the per-step disturbance in its control vector,
// and the applied command of the period's end. The arithmetic is numpy's, element by element, in
// the same order (np.maximum and np.minimum propagate NaN and return the second argument on a tie,
// % is numpy's remainder, asin the C library's as auv_libm_rows calls it), so the numbers are the
// same bit for bit; contraction to fused multiply-adds is off.
//
// A run whose command is not finite stops there (status 5, the period not stepped); a run whose
// period fails stops with auv_advance_rows's status (1, 2 or 4). Either way active[i] becomes 0 and
// stop_k[i] the failed period. Returns the number of runs, or -1 on a bad argument.
// Exported for ctypes; not part of the plugin interface.

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

int auv_advance_rows(const mjModel* ms, mjData* ds, const mjModel* mf, mjData* df, int n, int nstep,
                     double dt, mjtNum* phys, const mjtNum* control, int control_spec,
                     mjtNum* last_ctrl, int t_col, int q_col, int v_col, int qacc_adr, int body,
                     int sens_adr, int nsens, int env_adr, const double* weight,
                     const double* buoyancy, double max_speed, double max_rate, double* out,
                     int out_stride, int* status);

// the layout auv_env/runs/native_loop.py's _Chunk mirrors (ctypes.Structure); keep the two equal
typedef struct {
  // the plant, as auv_advance_rows takes it; the models and data of each run (n each)
  const mjModel* const* ms;
  mjData* const* ds;
  const mjModel* const* mf;
  mjData* const* df;
  int n, nstep, control_spec, nctrl, nstate;
  double dt;
  double* phys;       // (n, nstate)
  double* last_ctrl;  // (n, nctrl)
  int act[3], ud_dout, ud_cur[3];
  int t_col, q_col, v_col, qacc_adr, body, sens_adr, nsens, env_adr;
  const double* weight;
  const double* buoyancy;
  double max_speed, max_rate;
  double* table;  // (n, stride): the 26 state numbers, the plugin sensor, the env.* signals
  int stride, applied_col, parts_col, nparts, wave_col, env_col, nenv;
  // the stretch: periods k0 .. k0 + m - 1, inputs and logs at samples j0 .. j0 + m - 1 of the chunk
  int k0, m, j0, nin, nlog;
  double period;
  const double* refs;        // (n, nin, 7): z, z', z'', z''', psi, psi', u
  const double* noise;       // (n, nin, 11), or NULL
  const unsigned char* has_noise;  // (n)
  const double* dist_log;    // (n, nin, 4)
  const double* dist_steps;  // (n, nin, nstep, 4)
  // the logs: run i's column c at sample j is log[(i * ncol + c) * nlog + j], its columns the 33
  // base columns, the 13 signals (each role's from sig_at), the nhydro parts, then the nenv env.*
  double* log;
  int ncol, nsig, sig_at[3], nhydro, has_env;
  // the controllers: their settings per run, their state per run, the roles' sample counts
  int every[3];
  const double* pid;  // (n, 9): kp_z ki_z kd_z theta_max kp_theta ki_theta kd_theta delta_max ff
  const double* hdg;  // (n, 3): kp kd delta_max
  const double* spd;  // (n, 7): U_c kp ki thrust_min thrust_max ff x_uu
  double ts_pid, ts_spd;
  double* cstate;  // (n, 19): int_z int_theta int_u, the last command (3), the last signals (13)
  unsigned char* active;  // (n)
  int* status;            // (n)
  int* stop_k;            // (n)
} AuvChunk;

enum { NCSTATE = 19, NBASE = 33 };

static double np_max(double x, double y) { return isnan(x) ? x : isnan(y) ? y : (x > y ? x : y); }
static double np_min(double x, double y) { return isnan(x) ? x : isnan(y) ? y : (x < y ? x : y); }
static double np_clip(double x, double lim) { return np_min(np_max(x, -lim), lim); }

// numpy's float remainder (npy_divmod's modulus): the sign of the divisor, +0 for an exact zero
static double np_remainder(double a, double b) {
  double mod = fmod(a, b);
  if (!b) return mod;
  if (mod) {
    if ((b < 0) != (mod < 0)) mod += b;
  } else {
    mod = copysign(0.0, b);
  }
  return mod;
}

// controllers/pid_depth.py PidDepthBatch.step for one run: the fin, its 7 signals, the integrators
static double pid_step(const double* s, double* st, const double* y, const double* r, double ts,
                       double* sig) {
  const double depth = y[0], depth_rate = y[1], theta = y[3], u = y[5], q = y[9];
  const double e_z = depth - r[0];
  double ff = 0.0;
  if (s[8] != 0 && u > 0.1) ff = -asin(np_clip(r[1] / u, 1.0));
  const double theta_raw = ff + s[0] * e_z + s[1] * st[0] + s[2] * (depth_rate - r[1]);
  const double theta_c = np_clip(theta_raw, s[3]);
  const double e_t = theta - theta_c;
  const double delta_raw = s[4] * e_t + s[5] * st[1] + s[6] * q;
  const double delta = np_clip(delta_raw, s[7]);
  sig[0] = e_z, sig[1] = theta_c, sig[2] = ff, sig[3] = e_t, sig[4] = st[0], sig[5] = st[1];
  sig[6] = delta_raw;
  if ((theta_raw == theta_c) || (e_z * theta_raw < 0)) st[0] = st[0] + ts * e_z;
  if ((delta_raw == delta) || (e_t * delta_raw < 0)) st[1] = st[1] + ts * e_t;
  return delta;
}

// controllers/heading_pd.py HeadingPdBatch.step for one run: the rudder and its 2 signals
static double heading_step(const double* s, const double* y, const double* r, double* sig) {
  const double e = np_remainder(r[4] - y[4] + M_PI, 2.0 * M_PI) - M_PI;
  const double raw = -(s[0] * e + s[1] * (r[5] - y[10]));
  sig[0] = e, sig[1] = raw;
  return np_clip(raw, s[2]);
}

// controllers/speed_pi.py SpeedPiBatch.step for one run: the thrust, its 4 signals, the integrator
static double speed_step(const double* s, double* st, const double* y, const double* r, double ts,
                         double* sig) {
  const double u_d = isfinite(r[6]) ? r[6] : s[0];
  const double e = u_d - y[5];
  const double ff = s[5] != 0 ? -s[6] * u_d * fabs(u_d) : 0.0;
  const double raw = ff + s[1] * e + s[2] * st[0];
  const double thrust = np_min(np_max(raw, s[3]), s[4]);
  sig[0] = e, sig[1] = ff, sig[2] = st[0], sig[3] = raw;
  if ((raw == thrust) || (e * (raw - thrust) < 0)) st[0] = st[0] + ts * e;
  return thrust;
}

#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("fp-contract=off")))
#endif
int auv_chunk_rows(const AuvChunk* c) {
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif
  if (!c || c->n < 0 || c->m < 0 || c->nstep < 1 || c->nctrl < 1 || c->j0 < 0) return -1;
  if (c->j0 + c->m > c->nin || c->j0 + c->m > c->nlog || c->nsig != 13) return -1;
  if (c->ncol != NBASE + c->nsig + c->nhydro + (c->has_env ? c->nenv : 0)) return -1;
  for (int r = 0; r < 3; r++)
    if (c->every[r] < 1 || c->sig_at[r] < 0) return -1;
  const int n = c->n, nstep = c->nstep, nctrl = c->nctrl;
  double* control = (double*)malloc(sizeof(double) * (size_t)nstep * nctrl);
  if (!control) return -1;
  static const int width[3] = {7, 2, 4};
  for (int i = 0; i < n; i++) {
    if (!c->active[i]) continue;
    double* row = c->table + (size_t)i * c->stride;
    double* cs = c->cstate + (size_t)i * NCSTATE;
    double* cmd = cs + 3;
    double* held = cs + 6;  // depth 0..6, heading 7..8, speed 9..12
    static const int held_at[3] = {0, 7, 9};
    for (int p = 0; p < c->m; p++) {
      const int k = c->k0 + p, j = c->j0 + p;
      const size_t in = (size_t)i * c->nin + j;
      // the measurement: depth, depth rate, phi, theta, psi, u, v, w, p, q, r (and the noise)
      double y[11] = {row[3], row[21], row[4], row[5], row[6], row[7], row[8], row[9], row[10],
                      row[11], row[12]};
      if (c->noise && c->has_noise[i])
        for (int v = 0; v < 11; v++) y[v] = y[v] + c->noise[in * 11 + v];
      const double* ref = c->refs + in * 7;
      if (k % c->every[0] == 0)
        cmd[0] = pid_step(c->pid + (size_t)i * 9, cs, y, ref, c->ts_pid, held + held_at[0]);
      if (k % c->every[1] == 0)
        cmd[1] = heading_step(c->hdg + (size_t)i * 3, y, ref, held + held_at[1]);
      if (k % c->every[2] == 0)
        cmd[2] = speed_step(c->spd + (size_t)i * 7, cs + 2, y, ref, c->ts_spd, held + held_at[2]);
      // the period's log rows
      double* L = c->log + (size_t)i * c->ncol * c->nlog + j;  // column col at L[col * nlog]
      const size_t nl = (size_t)c->nlog;
      L[0] = (double)k * c->period;
      for (int v = 1; v < 19; v++) L[v * nl] = row[v];  // position, Euler angles, nu, nu_dot
      L[19 * nl] = row[21];
      for (int a = 0; a < 3; a++) L[(23 + a) * nl] = cmd[a];
      L[26 * nl] = ref[0], L[27 * nl] = ref[4], L[28 * nl] = ref[6];
      for (int v = 0; v < 4; v++) L[(29 + v) * nl] = c->dist_log[in * 4 + v];
      double* sg = L + NBASE * nl;
      for (int r = 0; r < 3; r++)
        for (int v = 0; v < width[r]; v++) sg[(c->sig_at[r] + v) * nl] = held[held_at[r] + v];
      double* h = sg + (size_t)c->nsig * nl;
      if (c->nhydro) {
        for (int v = 0; v < c->nparts; v++) h[v * nl] = row[c->parts_col + v];
        if (c->wave_col >= 0)
          for (int v = 0; v < 6; v++) h[(c->nparts + v) * nl] = row[c->wave_col + v];
      }
      if (c->has_env) {
        double* e = h + (size_t)c->nhydro * nl;
        for (int v = 0; v < c->nenv; v++) e[v * nl] = row[c->env_col + v];
      }
      if (!(isfinite(cmd[0]) && isfinite(cmd[1]) && isfinite(cmd[2]))) {
        c->status[i] = 5, c->active[i] = 0, c->stop_k[i] = k;
        break;
      }
      // the period: the command and the disturbance of each physics step in the control vector
      memset(control, 0, sizeof(double) * (size_t)nstep * nctrl);
      const double* ds = c->dist_steps + in * (size_t)nstep * 4;
      for (int s = 0; s < nstep; s++) {
        double* cv = control + (size_t)s * nctrl;
        for (int a = 0; a < 3; a++) cv[c->act[a]] = cmd[a];
        cv[c->ud_dout] = ds[4 * s];
        for (int a = 0; a < 3; a++) cv[c->ud_cur[a]] = ds[4 * s + 1 + a];
      }
      int st = 0;
      double* phys = c->phys + (size_t)i * c->nstate;
      double* last = c->last_ctrl + (size_t)i * nctrl;
      if (auv_advance_rows(c->ms[i], c->ds[i], c->mf[i], c->df[i], 1, nstep, c->dt, phys, control,
                           c->control_spec, last, c->t_col, c->q_col, c->v_col, c->qacc_adr,
                           c->body, c->sens_adr, c->nsens, c->env_adr, c->weight + i,
                           c->buoyancy + i, c->max_speed, c->max_rate, row, c->stride, &st) != 1) {
        free(control);
        return -1;
      }
      if (st) {
        c->status[i] = st, c->active[i] = 0, c->stop_k[i] = k;
        break;
      }
      for (int a = 0; a < 3; a++) L[(20 + a) * nl] = row[c->applied_col + a];
    }
  }
  free(control);
  return n;
}

// sizeof(AuvChunk): native_loop.py takes the C loop only from a library whose structure is the size
// of its own (an older build with another layout is left to the Python loop)
int auv_chunk_size(void) { return (int)sizeof(AuvChunk); }
