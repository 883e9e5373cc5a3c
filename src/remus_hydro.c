// Prestero's combined 6-DOF hydrodynamic model of the REMUS 100 as a MuJoCo engine plugin.
//
// One plugin instance is attached to the vehicle body (a free body whose frame uses SNAME axes:
// x forward, y starboard, z down; origin at the centre of buoyancy). It has two capabilities:
//
//   passive: adds the body-frame added-mass matrix to the generalized inertia d->M (after
//            mj_makeM) and refactors it with mj_factorM; adds every other hydrodynamic and
//            hydrostatic term to d->qfrc_passive.
//   sensor:  publishes the parts of the body-frame force [X Y Z K M N] and the applied actuator
//            values, computed by the same code that applies them.
//
// Coefficients come from the instance's <config> in the MJCF; every key is required.
// Runtime inputs: d->ctrl of the three actuators named in the config (commands);
// d->userdata[0..2] (if the model has nuserdata >= 3): water current in NED [m/s];
// d->userdata[3..8] (if nuserdata >= 9): an external disturbance wrench in the body frame
// [X Y Z K M N] about the origin (e.g. the paper's pitch moment D_out in userdata[7]).
// No global state: everything lives in the model, the data and the per-data plugin data.

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define PLUGIN_NAME "auv.remus100.hydrodynamics"

// ---------------------------------------------------------------------------------------------
// configuration keys

// numeric coefficients, in this order (the enum below indexes them)
#define COEF_LIST(X)                                                                        \
  X(W) X(B)                                                                                 \
  X(X_udot) X(Y_vdot) X(Z_wdot) X(K_pdot) X(M_qdot) X(N_rdot)                               \
  X(Y_rdot) X(N_vdot) X(Z_qdot) X(M_wdot)                                                   \
  X(X_wq) X(X_qq) X(X_vr) X(X_rr) X(Y_wp) X(Y_pq) X(Z_vp) X(Z_rp)                           \
  X(M_vp) X(M_rp) X(N_wp) X(N_pq)                                                           \
  X(X_uabsu) X(Y_vabsv) X(Y_rabsr) X(Z_wabsw) X(Z_qabsq) X(K_pabsp)                         \
  X(M_wabsw) X(M_qabsq) X(N_vabsv) X(N_rabsr)                                               \
  X(Y_uv) X(Y_ur) X(Z_uw) X(Z_uq) X(M_uw) X(M_uq) X(N_uv) X(N_ur)                           \
  X(Y_uudr) X(Z_uuds) X(M_uuds) X(N_uudr)                                                   \
  X(X_prop) X(K_prop)                                                                       \
  X(fin_limit) X(fin_tau) X(fin_rate) X(thrust_min) X(thrust_max)

#define AS_ENUM(name) C_##name,
enum { COEF_LIST(AS_ENUM) NCOEF };
#undef AS_ENUM

#define AS_STRING(name) #name,
static const char* kCoefNames[NCOEF] = {COEF_LIST(AS_STRING)};
#undef AS_STRING

// keys that are not plain numbers
enum { K_R_B = 0, K_TERMS, K_ACT_STERN, K_ACT_RUDDER, K_ACT_THRUST, NOTHER };
static const char* kOtherNames[NOTHER] = {"r_B", "terms", "stern_actuator", "rudder_actuator",
                                          "thrust_actuator"};

// coefficients that may be "inf"
static int allows_inf(int c) {
  return c == C_fin_limit || c == C_fin_rate || c == C_thrust_min || c == C_thrust_max;
}

// force parts, in sensor order
enum {
  P_ADDED_MASS = 0, P_DRAG, P_LIFT, P_FINS, P_PROPULSION, P_HYDROSTATICS, P_TRANSPORT, P_DISTURBANCE,
  NPART
};
static const char* kPartNames[NPART] = {"added_mass",   "drag",      "lift",       "fins",
                                        "propulsion",   "hydrostatics", "transport", "disturbance"};

#define NSENSOR (6 * NPART + 3)  // parts, then applied stern plane, rudder, thrust
#define NSTATE 2                 // applied stern plane and rudder (used with servo dynamics)

static const char* kAttributes[NCOEF + NOTHER];

// ---------------------------------------------------------------------------------------------
// per-data instance

typedef struct {
  int body;          // vehicle body id
  int dofadr;        // first dof of its free joint
  int Madr[6][6];    // index into d->M of the lower-triangle entry (i >= j)
  int sensor;        // sensor id of the plugin sensor, -1 if none
  int act[3];        // actuator ids: stern plane, rudder, thrust
  int enabled[NPART];
  int servo;         // 1 if fin lag or rate limit is active
  mjtNum c[NCOEF];
  mjtNum r_B[3];
  mjtNum Ma[6][6];   // body-frame added-mass matrix (positive definite), about the origin
  mjtNum lastM[21];  // values this plugin last left in d->M (idempotency check)
  int haveLast;
  mjtNum parts[NPART][6];
  mjtNum applied[3];
} Hydro;

// ---------------------------------------------------------------------------------------------
// configuration parsing

static int parse_number(const char* s, mjtNum* out, int inf_ok) {
  if (!s) return 0;
  while (*s == ' ' || *s == '\t') s++;
  if (!*s) return 0;
  char* end = NULL;
  double v = strtod(s, &end);
  while (end && (*end == ' ' || *end == '\t')) end++;
  if (!end || *end) return 0;
  if (isnan(v)) return 0;
  if (isinf(v) && !inf_ok) return 0;
  *out = v;
  return 1;
}

static int config_error(const char* key, const char* value, const char* expected) {
  if (value) {
    mju_warning("%s: config key '%s' has malformed value '%s' (expected %s)", PLUGIN_NAME, key,
                value, expected);
  } else {
    mju_warning("%s: missing config key '%s' (expected %s)", PLUGIN_NAME, key, expected);
  }
  return -1;
}

static int find_actuator(const mjModel* m, int instance, const char* key, int* id) {
  const char* name = mj_getPluginConfig(m, instance, key);
  if (!name || !*name) return config_error(key, name, "an actuator name");
  *id = mj_name2id(m, mjOBJ_ACTUATOR, name);
  if (*id < 0) {
    mju_warning("%s: config key '%s' names actuator '%s', which the model does not have",
                PLUGIN_NAME, key, name);
    return -1;
  }
  return 0;
}

static int parse_terms(const char* s, int enabled[NPART]) {
  for (int p = 0; p < NPART; p++) enabled[p] = 0;
  if (!s) return -1;
  char buf[512];
  snprintf(buf, sizeof(buf), "%s", s);
  int any = 0;
  for (char* tok = strtok(buf, " ,\t"); tok; tok = strtok(NULL, " ,\t")) {
    int found = 0;
    if (!strcmp(tok, "all")) {
      for (int p = 0; p < NPART; p++) enabled[p] = 1;
      found = 1;
    } else if (!strcmp(tok, "none")) {
      found = 1;
    }
    // the transport term belongs to the added mass and is not selectable on its own
    for (int p = 0; p < P_TRANSPORT && !found; p++) {  // transport, disturbance: not selectable
      if (!strcmp(tok, kPartNames[p])) {
        enabled[p] = 1;
        found = 1;
      }
    }
    if (!found) return -1;
    any = 1;
  }
  enabled[P_TRANSPORT] = enabled[P_ADDED_MASS];
  enabled[P_DISTURBANCE] = 1;  // an external input, not a model term
  return any ? 0 : -1;
}

static int hydro_configure(const mjModel* m, int instance, Hydro* h) {
  for (int k = 0; k < NCOEF; k++) {
    const char* s = mj_getPluginConfig(m, instance, kCoefNames[k]);
    if (!s || !*s) return config_error(kCoefNames[k], NULL, allows_inf(k) ? "a number or inf" : "a number");
    if (!parse_number(s, &h->c[k], allows_inf(k))) {
      return config_error(kCoefNames[k], s, allows_inf(k) ? "a number or inf" : "a finite number");
    }
  }
  // r_B: three numbers
  const char* s = mj_getPluginConfig(m, instance, kOtherNames[K_R_B]);
  if (!s || !*s) return config_error("r_B", NULL, "three numbers");
  {
    double v[3];
    char tail[8] = "";
    if (sscanf(s, " %lf %lf %lf %7s", v, v + 1, v + 2, tail) != 3 || !isfinite(v[0]) ||
        !isfinite(v[1]) || !isfinite(v[2])) {
      return config_error("r_B", s, "three numbers");
    }
    for (int i = 0; i < 3; i++) h->r_B[i] = v[i];
  }
  s = mj_getPluginConfig(m, instance, kOtherNames[K_TERMS]);
  if (!s || !*s) return config_error("terms", NULL, "a list of force parts");
  if (parse_terms(s, h->enabled)) {
    return config_error("terms", s,
                        "'all', 'none' or names from: added_mass drag lift fins propulsion "
                        "hydrostatics");
  }
  if (find_actuator(m, instance, kOtherNames[K_ACT_STERN], &h->act[0])) return -1;
  if (find_actuator(m, instance, kOtherNames[K_ACT_RUDDER], &h->act[1])) return -1;
  if (find_actuator(m, instance, kOtherNames[K_ACT_THRUST], &h->act[2])) return -1;

  // range checks
  if (!(h->c[C_fin_limit] > 0)) return config_error("fin_limit", mj_getPluginConfig(m, instance, "fin_limit"), "a positive angle [rad] or inf");
  if (!(h->c[C_fin_tau] >= 0)) return config_error("fin_tau", mj_getPluginConfig(m, instance, "fin_tau"), "a time constant >= 0 [s]");
  if (!(h->c[C_fin_rate] > 0)) return config_error("fin_rate", mj_getPluginConfig(m, instance, "fin_rate"), "a positive rate [rad/s] or inf");
  if (!(h->c[C_thrust_max] >= h->c[C_thrust_min])) return config_error("thrust_max", mj_getPluginConfig(m, instance, "thrust_max"), "a number >= thrust_min");
  if (h->c[C_X_prop] == 0) return config_error("X_prop", mj_getPluginConfig(m, instance, "X_prop"), "a non-zero nominal thrust [N]");
  if (h->c[C_Y_rdot] != h->c[C_N_vdot]) return config_error("N_vdot", mj_getPluginConfig(m, instance, "N_vdot"), "a value equal to Y_rdot (the added-mass matrix is symmetric)");
  if (h->c[C_Z_qdot] != h->c[C_M_wdot]) return config_error("M_wdot", mj_getPluginConfig(m, instance, "M_wdot"), "a value equal to Z_qdot (the added-mass matrix is symmetric)");
  h->servo = (h->c[C_fin_tau] > 0) || isfinite(h->c[C_fin_rate]);

  // body-frame added-mass matrix (Fossen's M_A = -[derivatives])
  memset(h->Ma, 0, sizeof(h->Ma));
  const mjtNum* c = h->c;
  h->Ma[0][0] = -c[C_X_udot];
  h->Ma[1][1] = -c[C_Y_vdot];
  h->Ma[1][5] = -c[C_Y_rdot];
  h->Ma[2][2] = -c[C_Z_wdot];
  h->Ma[2][4] = -c[C_Z_qdot];
  h->Ma[3][3] = -c[C_K_pdot];
  h->Ma[4][2] = -c[C_M_wdot];
  h->Ma[4][4] = -c[C_M_qdot];
  h->Ma[5][1] = -c[C_N_vdot];
  h->Ma[5][5] = -c[C_N_rdot];
  return 0;
}

static int hydro_locate(const mjModel* m, int instance, Hydro* h) {
  h->body = -1;
  for (int b = 0; b < m->nbody; b++) {
    if (m->body_plugin[b] == instance) {
      h->body = b;
      break;
    }
  }
  if (h->body < 0) {
    mju_warning("%s: the plugin instance must be attached to the vehicle body", PLUGIN_NAME);
    return -1;
  }
  int jnt = m->body_jntadr[h->body];
  if (m->body_jntnum[h->body] != 1 || m->jnt_type[jnt] != mjJNT_FREE) {
    mju_warning("%s: the vehicle body must have exactly one free joint", PLUGIN_NAME);
    return -1;
  }
  h->dofadr = m->jnt_dofadr[jnt];
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j < 6; j++) h->Madr[i][j] = -1;
    int row = h->dofadr + i;
    int adr = m->M_rowadr[row];
    for (int k = 0; k < m->M_rownnz[row]; k++) {
      int col = m->M_colind[adr + k] - h->dofadr;
      if (col >= 0 && col <= i) h->Madr[i][col] = adr + k;
    }
    for (int j = 0; j <= i; j++) {
      if (h->Madr[i][j] < 0) {
        mju_warning("%s: the mass matrix of the vehicle body has no slot (%d, %d); the body is "
                    "'simple' (diagonal inertia block). Give it a centre-of-gravity offset, a child "
                    "body or simple=\"false\"",
                    PLUGIN_NAME, i, j);
        return -1;
      }
    }
  }
  h->sensor = -1;
  for (int s = 0; s < m->nsensor; s++) {
    if (m->sensor_type[s] == mjSENS_PLUGIN && m->sensor_plugin[s] == instance) {
      h->sensor = s;
      break;
    }
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------
// physics

static mjtNum clampd(mjtNum x, mjtNum lo, mjtNum hi) { return x < lo ? lo : (x > hi ? hi : x); }

// applied actuator values from commands (and the servo state when lag or rate limits are active)
static void applied_values(const mjModel* m, const mjData* d, int instance, Hydro* h) {
  const mjtNum lim = h->c[C_fin_limit];
  if (h->servo) {
    const mjtNum* st = d->plugin_state + m->plugin_stateadr[instance];
    h->applied[0] = st[0];
    h->applied[1] = st[1];
  } else {
    h->applied[0] = clampd(d->ctrl[h->act[0]], -lim, lim);
    h->applied[1] = clampd(d->ctrl[h->act[1]], -lim, lim);
  }
  h->applied[2] = clampd(d->ctrl[h->act[2]], h->c[C_thrust_min], h->c[C_thrust_max]);
}

static void compute_parts(const mjModel* m, const mjData* d, Hydro* h, const mjtNum nu[6],
                          const mjtNum g_b[3]) {
  const mjtNum* c = h->c;
  const mjtNum u = nu[0], v = nu[1], w = nu[2], p = nu[3], q = nu[4], r = nu[5];
  const mjtNum ds = h->applied[0], dr = h->applied[1], T = h->applied[2];
  memset(h->parts, 0, sizeof(h->parts));
  mjtNum* f;

  // added-mass Coriolis and centripetal terms: Prestero's cross terms plus the u-coupled parts
  // derived from the added-mass derivatives (Munk moment etc.), so that the set is
  // energy-conserving (-C_A(nu) nu with C_A skew-symmetric for the tabled coefficients)
  const mjtNum Y_ura = c[C_X_udot], Z_uqa = -c[C_X_udot];
  const mjtNum M_uwa = c[C_X_udot] - c[C_Z_wdot], M_uqa = -c[C_Z_qdot];
  const mjtNum N_uva = c[C_Y_vdot] - c[C_X_udot], N_ura = c[C_Y_rdot];
  f = h->parts[P_ADDED_MASS];
  f[0] = c[C_X_wq] * w * q + c[C_X_qq] * q * q + c[C_X_vr] * v * r + c[C_X_rr] * r * r;
  f[1] = c[C_Y_wp] * w * p + c[C_Y_pq] * p * q + Y_ura * u * r;
  f[2] = c[C_Z_vp] * v * p + c[C_Z_rp] * r * p + Z_uqa * u * q;
  f[3] = 0;
  f[4] = c[C_M_vp] * v * p + c[C_M_rp] * r * p + M_uwa * u * w + M_uqa * u * q;
  f[5] = c[C_N_wp] * w * p + c[C_N_pq] * p * q + N_uva * u * v + N_ura * u * r;

  // quadratic (cross-flow) drag
  f = h->parts[P_DRAG];
  f[0] = c[C_X_uabsu] * u * fabs(u);
  f[1] = c[C_Y_vabsv] * v * fabs(v) + c[C_Y_rabsr] * r * fabs(r);
  f[2] = c[C_Z_wabsw] * w * fabs(w) + c[C_Z_qabsq] * q * fabs(q);
  f[3] = c[C_K_pabsp] * p * fabs(p);
  f[4] = c[C_M_wabsw] * w * fabs(w) + c[C_M_qabsq] * q * fabs(q);
  f[5] = c[C_N_vabsv] * v * fabs(v) + c[C_N_rabsr] * r * fabs(r);

  // body and fin lift: Prestero's combined coefficients less their added-mass parts
  f = h->parts[P_LIFT];
  f[1] = c[C_Y_uv] * u * v + (c[C_Y_ur] - Y_ura) * u * r;
  f[2] = c[C_Z_uw] * u * w + (c[C_Z_uq] - Z_uqa) * u * q;
  f[4] = (c[C_M_uw] - M_uwa) * u * w + (c[C_M_uq] - M_uqa) * u * q;
  f[5] = (c[C_N_uv] - N_uva) * u * v + (c[C_N_ur] - N_ura) * u * r;

  // control fins
  f = h->parts[P_FINS];
  f[1] = c[C_Y_uudr] * u * u * dr;
  f[2] = c[C_Z_uuds] * u * u * ds;
  f[4] = c[C_M_uuds] * u * u * ds;
  f[5] = c[C_N_uudr] * u * u * dr;

  // propeller: thrust along x, roll torque scaled with thrust (K_prop at the nominal X_prop)
  f = h->parts[P_PROPULSION];
  f[0] = T;
  f[3] = c[C_K_prop] * T / c[C_X_prop];

  // hydrostatics: weight W at the centre of gravity, buoyancy B at the centre of buoyancy
  f = h->parts[P_HYDROSTATICS];
  const mjtNum* rG = m->body_ipos + 3 * h->body;
  mjtNum Wg[3] = {c[C_W] * g_b[0], c[C_W] * g_b[1], c[C_W] * g_b[2]};
  mjtNum Bg[3] = {-c[C_B] * g_b[0], -c[C_B] * g_b[1], -c[C_B] * g_b[2]};
  mjtNum mW[3], mB[3];
  mju_cross(mW, rG, Wg);
  mju_cross(mB, h->r_B, Bg);
  for (int i = 0; i < 3; i++) {
    f[i] = Wg[i] + Bg[i];
    f[3 + i] = mW[i] + mB[i];
  }

  // transport term of the generalized coordinates: MuJoCo's free-joint linear velocity is in
  // the world frame, so d/dt of the body-frame velocity carries -omega x v; this is M_A [w x v; 0]
  f = h->parts[P_TRANSPORT];
  mjtNum wxv[3];
  mju_cross(wxv, nu + 3, nu);
  for (int i = 0; i < 6; i++) {
    f[i] = h->Ma[i][0] * wxv[0] + h->Ma[i][1] * wxv[1] + h->Ma[i][2] * wxv[2];
  }

  // external disturbance wrench, body frame
  if (m->nuserdata >= 9) {
    for (int i = 0; i < 6; i++) h->parts[P_DISTURBANCE][i] = d->userdata[3 + i];
  }

  for (int p = 0; p < NPART; p++) {
    if (!h->enabled[p]) memset(h->parts[p], 0, sizeof(h->parts[p]));
  }
}

// add T' Ma T to the lower triangle of d->M; T = blockdiag(R', I)
static void add_added_mass(const mjModel* m, mjData* d, Hydro* h, const mjtNum R[9]) {
  // do nothing if d->M still holds exactly what this plugin left there (pipeline re-run without
  // mj_makeM, e.g. mj_forwardSkip(mjSTAGE_POS)): the factorization is already the right one
  if (h->haveLast) {
    int same = 1, k = 0;
    for (int i = 0; i < 6 && same; i++)
      for (int j = 0; j <= i; j++, k++)
        if (d->M[h->Madr[i][j]] != h->lastM[k]) {
          same = 0;
          break;
        }
    if (same) return;
  }
  mjtNum A[6][6];
  // blocks in body frame: Ma = [[A11 A12] [A21 A22]]; generalized: [[R A11 R', R A12], [A21 R', A22]]
  mjtNum Rm[3][3];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) Rm[i][j] = R[3 * i + j];
  for (int bi = 0; bi < 2; bi++) {
    for (int bj = 0; bj < 2; bj++) {
      for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
          mjtNum s = 0;
          for (int k = 0; k < 3; k++) {
            for (int l = 0; l < 3; l++) {
              mjtNum left = bi == 0 ? Rm[i][k] : (i == k);
              mjtNum right = bj == 0 ? Rm[j][l] : (j == l);
              s += left * h->Ma[3 * bi + k][3 * bj + l] * right;
            }
          }
          A[3 * bi + i][3 * bj + j] = s;
        }
      }
    }
  }
  int k = 0;
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j <= i; j++, k++) {
      d->M[h->Madr[i][j]] += A[i][j];
      h->lastM[k] = d->M[h->Madr[i][j]];
    }
  }
  h->haveLast = 1;
  mj_factorM(m, d);
}

static void hydro_passive(const mjModel* m, mjData* d, int instance, Hydro* h) {
  const mjtNum* R = d->xmat + 9 * h->body;  // body -> world
  const mjtNum* qvel = d->qvel + h->dofadr;
  mjtNum vrel_w[3] = {qvel[0], qvel[1], qvel[2]};
  if (m->nuserdata >= 3) {  // current in NED -> MuJoCo world (x north, y west, z up)
    vrel_w[0] -= d->userdata[0];
    vrel_w[1] += d->userdata[1];
    vrel_w[2] += d->userdata[2];
  }
  mjtNum nu[6];
  mju_mulMatTVec3(nu, R, vrel_w);
  nu[3] = qvel[3];
  nu[4] = qvel[4];
  nu[5] = qvel[5];
  const mjtNum down_w[3] = {0, 0, -1};
  mjtNum g_b[3];
  mju_mulMatTVec3(g_b, R, down_w);

  applied_values(m, d, instance, h);
  compute_parts(m, d, h, nu, g_b);

  mjtNum tau[6] = {0};
  for (int p = 0; p < NPART; p++)
    for (int i = 0; i < 6; i++) tau[i] += h->parts[p][i];
  mjtNum f_w[3];
  mju_mulMatVec3(f_w, R, tau);
  mjtNum* qfrc = d->qfrc_passive + h->dofadr;
  for (int i = 0; i < 3; i++) {
    qfrc[i] += f_w[i];
    qfrc[3 + i] += tau[3 + i];
  }
  if (h->enabled[P_ADDED_MASS]) add_added_mass(m, d, h, R);
}

// ---------------------------------------------------------------------------------------------
// callbacks

static int hydro_nstate(const mjModel* m, int instance) { return NSTATE; }

static int hydro_nsensordata(const mjModel* m, int instance, int sensor_id) { return NSENSOR; }

static int hydro_init(const mjModel* m, mjData* d, int instance) {
  Hydro* h = (Hydro*)calloc(1, sizeof(Hydro));
  if (!h) {
    mju_warning("%s: out of memory", PLUGIN_NAME);
    return -1;
  }
  if (hydro_configure(m, instance, h) || hydro_locate(m, instance, h)) {
    free(h);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)h;
  return 0;
}

static void hydro_destroy(mjData* d, int instance) {
  free((Hydro*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

static void hydro_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  Hydro* hs = (Hydro*)src->plugin_data[instance];
  Hydro* hd = (Hydro*)dest->plugin_data[instance];
  if (hs && hd) memcpy(hd, hs, sizeof(Hydro));
}

static void hydro_reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
  for (int i = 0; i < NSTATE; i++) plugin_state[i] = 0;
  Hydro* h = (Hydro*)plugin_data;
  if (h) h->haveLast = 0;
}

static void hydro_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  Hydro* h = (Hydro*)d->plugin_data[instance];
  if (!h) return;
  if (capability_bit & mjPLUGIN_PASSIVE) hydro_passive(m, d, instance, h);
  if ((capability_bit & mjPLUGIN_SENSOR) && h->sensor >= 0) {
    mjtNum* out = d->sensordata + m->sensor_adr[h->sensor];
    for (int p = 0; p < NPART; p++)
      for (int i = 0; i < 6; i++) out[6 * p + i] = h->parts[p][i];
    for (int i = 0; i < 3; i++) out[6 * NPART + i] = h->applied[i];
  }
}

// fin servo: exact first-order lag over one step, then the rate limit, then the position limit
static void hydro_advance(const mjModel* m, mjData* d, int instance) {
  Hydro* h = (Hydro*)d->plugin_data[instance];
  if (!h) return;
  mjtNum* st = d->plugin_state + m->plugin_stateadr[instance];
  const mjtNum lim = h->c[C_fin_limit], tau = h->c[C_fin_tau], rate = h->c[C_fin_rate];
  const mjtNum dt = m->opt.timestep;
  for (int i = 0; i < 2; i++) {
    mjtNum cmd = clampd(d->ctrl[h->act[i]], -lim, lim);
    if (!h->servo) {
      st[i] = cmd;
      continue;
    }
    mjtNum target = tau > 0 ? st[i] + (cmd - st[i]) * (1 - exp(-dt / tau)) : cmd;
    if (isfinite(rate)) target = clampd(target, st[i] - rate * dt, st[i] + rate * dt);
    st[i] = clampd(target, -lim, lim);
  }
}

mjPLUGIN_LIB_INIT(remus_hydro) {
  for (int k = 0; k < NCOEF; k++) kAttributes[k] = kCoefNames[k];
  for (int k = 0; k < NOTHER; k++) kAttributes[NCOEF + k] = kOtherNames[k];
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = PLUGIN_NAME;
  plugin.capabilityflags = mjPLUGIN_PASSIVE | mjPLUGIN_SENSOR;
  plugin.needstage = mjSTAGE_VEL;
  plugin.nattribute = NCOEF + NOTHER;
  plugin.attributes = kAttributes;
  plugin.nstate = hydro_nstate;
  plugin.nsensordata = hydro_nsensordata;
  plugin.init = hydro_init;
  plugin.destroy = hydro_destroy;
  plugin.copy = hydro_copy;
  plugin.reset = hydro_reset;
  plugin.compute = hydro_compute;
  plugin.advance = hydro_advance;
  mjp_registerPlugin(&plugin);
}
