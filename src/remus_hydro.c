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
// Coefficients come from the instance's <config> in the MJCF; every key is required except
// fin_site and prop_site (the sites of the fins' and propeller's wet fraction, by default the
// stern-plane and thrust actuators' sites: a model whose actuators act on the joint names them).
// Runtime inputs: d->ctrl of the three actuators named in the config (commands);
// d->userdata[0..2] (if the model has nuserdata >= 3): water current in NED [m/s];
// d->userdata[3..8] (if nuserdata >= 9): an external disturbance wrench in the body frame
// [X Y Z K M N] about the origin (e.g. the paper's pitch moment D_out in userdata[7]).
//
// The sea (config keys surface, waves, hull_*, g): with surface="on" the water has a free surface
// at MuJoCo world z = 0 (NED depth 0), displaced by the configured wave components. The submerged
// volume of the hull (a Myring body of revolution, hull_* keys) under the local, inclined waterline
// is integrated along the hull (composite Gauss-Legendre over circular sections, each cut exactly by
// the waterline plane); buoyancy scales with the submerged fraction f = V_sub / V_hull and acts at
// the centroid of the submerged part (shifted from r_B by the centroid's move); added mass, drag,
// lift and the added-mass velocity terms scale with f, the fins and the propeller with the wet
// fraction of the hull section at their station. A vehicle whose whole hull lies below the lowest
// possible surface gets f = 1 exactly and no wave-free number changes. Waves (Airy, over water of
// depth water_depth: cosh / sinh profiles, exp(-k z) in deep water) add
// their orbital velocity at the centre of buoyancy to the current (relative velocity) and their
// local acceleration a gives the force f (M_A + rho V [I; S(r_CB)]) [R' a; 0] (Froude-Krylov plus
// added mass), evaluated at every call (every integrator stage) from d->time and the pose.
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
  X(fin_limit) X(fin_tau) X(fin_rate) X(thrust_min) X(thrust_max)                          \
  X(hull_a) X(hull_a_offset) X(hull_b) X(hull_c) X(hull_c_offset) X(hull_n) X(hull_theta)   \
  X(hull_d) X(hull_x_nose) X(hull_panels) X(g)

#define AS_ENUM(name) C_##name,
enum { COEF_LIST(AS_ENUM) NCOEF };
#undef AS_ENUM

#define AS_STRING(name) #name,
static const char* kCoefNames[NCOEF] = {COEF_LIST(AS_STRING)};
#undef AS_STRING

// keys that are not plain numbers
enum {
  K_R_B = 0, K_TERMS, K_ACT_STERN, K_ACT_RUDDER, K_ACT_THRUST, K_SURFACE, K_WAVES,
  K_FIN_SITE, K_PROP_SITE,  // optional (see wet_site)
  K_WATER_DEPTH,            // optional: water depth for the waves [m] (absent or inf: deep water)
  NOTHER
};
static const char* kOtherNames[NOTHER] = {"r_B", "terms", "stern_actuator", "rudder_actuator",
                                          "thrust_actuator", "surface", "waves", "fin_site",
                                          "prop_site", "water_depth"};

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

// environment outputs, after the parts, the applied values and the wave force
enum {
  E_SURFACE = 0,  // 1 if the free surface is on
  E_FRACTION,     // submerged volume fraction f of the hull
  E_ETA,          // wave elevation upward [m] at the horizontal position of the body origin
  E_TOP,          // height [m] of the highest hull point above the local surface (> 0: broached)
  E_VW,           // wave orbital velocity at the body origin, NED [m/s] (3 values)
  E_AW = E_VW + 3,  // wave local acceleration at the body origin, NED [m/s^2] (3 values)
  E_FIN_WET = E_AW + 3,  // wet fraction of the hull section at the stern-plane station
  E_PROP_WET,     // wet fraction of the hull section at the propeller station
  NENV
};

#define MAXWAVE 512           // wave components
#define MAXPANEL 32           // Gauss-Legendre panels per hull segment (nose, middle, tail)
#define NGAUSS 4
#define MAXSTATION (3 * MAXPANEL * NGAUSS)
#define NCHEB 12              // Chebyshev nodes of the surface elevation along the hull
#define CHEB_KL_MAX 4.0       // interpolate when every k * hull length is below this

// parts, then applied stern plane, rudder, thrust, then the wave force, then the environment
#define NSENSOR (6 * NPART + 3 + 6 + NENV)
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
  // sites whose hull station gives the wet fraction of the fins and of the propeller: the optional
  // keys fin_site and prop_site, else the stern-plane and thrust actuators' sites (-1: none, the
  // actuator does not act on a site)
  int wet_site[2];
  int enabled[NPART];
  int servo;         // 1 if fin lag or rate limit is active
  mjtNum c[NCOEF];
  mjtNum r_B[3];
  mjtNum Ma[6][6];   // body-frame added-mass matrix (positive definite), about the origin
  mjtNum lastM[21];  // values this plugin last left in d->M (idempotency check)
  // the terms of T' Ma T that are not identically zero (see am_terms): those of lower-triangle
  // entry e are am_ma[t], am_left[t], am_right[t] for t in [am_first[e], am_first[e + 1])
  int am_first[22];
  mjtNum am_ma[21 * 9];              // Ma[3 bi + k][3 bj + l]
  int am_left[21 * 9], am_right[21 * 9];  // R[i][k], R[j][l] as indices into R (-1: the factor 1)
  int haveLast;
  mjtNum parts[NPART][6];
  mjtNum applied[3];
  // the sea
  int surface;                  // 1: free surface at world z = 0
  int nwave;                    // wave components: amplitude [m], omega [rad/s], k [rad/m],
  mjtNum wave[MAXWAVE][7];      //   cos and sin of the direction (toward, from north), phase [rad],
                                //   1 / (1 - exp(-2 k h)) (1 in deep water)
  mjtNum water_depth;           // h [m]: the depth profiles cosh / sinh (k (h - z)) / sinh (k h);
  int finite_depth;             //   inf (finite_depth 0): deep water, exp(-k z)
  mjtNum eta_max;               // sum of the amplitudes [m]
  int nst;                      // hull quadrature stations: body x [m], weight [m], radius [m]
  mjtNum st_x[MAXSTATION], st_w[MAXSTATION], st_r[MAXSTATION];
  // buoyancy quadrature weights st_w * (1 + alpha (x - xc0)): the displaced volume weighted along
  // the hull so that its total is V0 and its centroid x_B (see parse_sea)
  mjtNum st_bw[MAXSTATION];
  mjtNum f_buoy;                // buoyancy fraction at the current call (weighted wet volume / V0)
  // the elevation along the hull: exact at NCHEB Chebyshev nodes (body x), interpolated to the
  // stations (interp[i][j]); the error is below ((k L / 2)^NCHEB / NCHEB!) of each amplitude
  int cheb;
  mjtNum cheb_x[NCHEB];
  mjtNum interp[MAXSTATION][NCHEB];
  mjtNum x_nose, x_tail, r_tail, r_max;
  mjtNum V0, xc0;               // hull volume [m^3] and its centroid x [m] (same quadrature)
  mjtNum wave_force[6];         // Froude-Krylov and added-mass force of the wave acceleration
  mjtNum env[NENV];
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

// ---------------------------------------------------------------------------------------------
// the sea: hull geometry (Myring profile, Prestero 2001 Table 2.1) and wave components

// hull radius [m] at distance xi aft of the nose tip (Myring profile, as models/remus100/make_hull.py)
static mjtNum myring_radius(const mjtNum* c, mjtNum xi) {
  const mjtNum a = c[C_hull_a], aoff = c[C_hull_a_offset], b = c[C_hull_b], cc = c[C_hull_c];
  const mjtNum n = c[C_hull_n], th = c[C_hull_theta], d = c[C_hull_d];
  const mjtNum l_nose = a - aoff, l_f = l_nose + b;
  if (xi <= l_nose) {
    mjtNum e = (xi + aoff - a) / a;
    mjtNum v = 1.0 - e * e;
    return 0.5 * d * pow(v > 0 ? v : 0.0, 1.0 / n);
  }
  if (xi <= l_f) return 0.5 * d;
  mjtNum s = xi - l_f;
  return 0.5 * d - (3 * d / (2 * cc * cc) - tan(th) / cc) * s * s +
         (d / (cc * cc * cc) - tan(th) / (cc * cc)) * s * s * s;
}

static int parse_sea(const mjModel* m, int instance, Hydro* h) {
  const mjtNum* c = h->c;
  const char* s = mj_getPluginConfig(m, instance, kOtherNames[K_SURFACE]);
  if (!s || !*s) return config_error("surface", NULL, "on or off");
  if (!strcmp(s, "on")) {
    h->surface = 1;
  } else if (!strcmp(s, "off")) {
    h->surface = 0;
  } else {
    return config_error("surface", s, "on or off");
  }
  // hull profile
  const int geom[] = {C_hull_a, C_hull_b, C_hull_c, C_hull_n, C_hull_d};
  for (int i = 0; i < 5; i++) {
    if (!(c[geom[i]] > 0)) return config_error(kCoefNames[geom[i]], mj_getPluginConfig(m, instance, kCoefNames[geom[i]]), "a positive number");
  }
  if (!(c[C_hull_a_offset] >= 0 && c[C_hull_a_offset] < c[C_hull_a])) return config_error("hull_a_offset", mj_getPluginConfig(m, instance, "hull_a_offset"), "a length in [0, hull_a) [m]");
  if (!(c[C_hull_c_offset] >= 0 && c[C_hull_c_offset] < c[C_hull_c])) return config_error("hull_c_offset", mj_getPluginConfig(m, instance, "hull_c_offset"), "a length in [0, hull_c) [m]");
  if (!(c[C_g] > 0)) return config_error("g", mj_getPluginConfig(m, instance, "g"), "a positive acceleration [m/s^2]");
  int panels = (int)c[C_hull_panels];
  if (!(c[C_hull_panels] == panels && panels >= 1 && panels <= MAXPANEL)) return config_error("hull_panels", mj_getPluginConfig(m, instance, "hull_panels"), "a whole number from 1 to 32");
  const mjtNum l_nose = c[C_hull_a] - c[C_hull_a_offset], l_f = l_nose + c[C_hull_b];
  const mjtNum length = l_f + c[C_hull_c] - c[C_hull_c_offset];
  const mjtNum seg[4] = {0, l_nose, l_f, length};
  // 4-point Gauss-Legendre nodes and weights on [-1, 1]
  const mjtNum gx[NGAUSS] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526};
  const mjtNum gw[NGAUSS] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538};
  h->nst = 0;
  h->V0 = 0;
  mjtNum mx = 0;
  h->r_max = 0;
  for (int sg = 0; sg < 3; sg++) {
    mjtNum len = (seg[sg + 1] - seg[sg]) / panels;
    for (int pn = 0; pn < panels; pn++) {
      mjtNum mid = seg[sg] + (pn + 0.5) * len;
      for (int k = 0; k < NGAUSS; k++) {
        mjtNum xi = mid + 0.5 * len * gx[k];
        int i = h->nst++;
        h->st_x[i] = c[C_hull_x_nose] - xi;
        h->st_w[i] = 0.5 * len * gw[k];
        h->st_r[i] = myring_radius(c, xi);
        mjtNum a = M_PI * h->st_r[i] * h->st_r[i] * h->st_w[i];
        h->V0 += a;
        mx += a * h->st_x[i];
        if (h->st_r[i] > h->r_max) h->r_max = h->st_r[i];
      }
    }
  }
  h->xc0 = mx / h->V0;
  h->x_nose = c[C_hull_x_nose];
  h->x_tail = c[C_hull_x_nose] - length;
  h->r_tail = myring_radius(c, length);
  // buoyancy weight along the hull, w(x) = 1 + alpha (x - xc0) with alpha = V0 (x_B - xc0) / I2,
  // I2 = int (x - xc0)^2 dV: int w dV = V0 and int w x dV = V0 x_B, so the submerged hull's buoyancy
  // acts at Prestero's r_B (x_B differs from the Myring centroid xc0). Each element of the hull
  // carries the buoyancy w rho g dV while wet: the hydrostatic wrench is the gradient of the
  // potential -sum_wet w rho g dV (height below the surface), so it is conservative (a symmetric
  // stiffness at every equilibrium), which a fixed offset of the wet centroid is not.
  {
    mjtNum I2 = 0;
    for (int i = 0; i < h->nst; i++) {
      const mjtNum dx = h->st_x[i] - h->xc0;
      I2 += M_PI * h->st_r[i] * h->st_r[i] * h->st_w[i] * dx * dx;
    }
    const mjtNum alpha = h->V0 * (h->r_B[0] - h->xc0) / I2;
    const mjtNum w_nose = 1 + alpha * (h->x_nose - h->xc0), w_tail = 1 + alpha * (h->x_tail - h->xc0);
    if (!(w_nose > 0 && w_tail > 0))
      return config_error("r_B", mj_getPluginConfig(m, instance, kOtherNames[K_R_B]),
                          "a centre of buoyancy close enough to the hull's centroid for a positive buoyancy weight along the hull");
    for (int i = 0; i < h->nst; i++) h->st_bw[i] = h->st_w[i] * (1 + alpha * (h->st_x[i] - h->xc0));
  }
  // Chebyshev nodes (first kind) over the hull and the barycentric interpolation to the stations
  {
    const mjtNum mid = 0.5 * (h->x_nose + h->x_tail), half = 0.5 * (h->x_nose - h->x_tail);
    mjtNum wj[NCHEB];
    for (int j = 0; j < NCHEB; j++) {
      const mjtNum a = M_PI * (2 * j + 1) / (2.0 * NCHEB);
      h->cheb_x[j] = mid + half * cos(a);
      wj[j] = ((j % 2) ? -1.0 : 1.0) * sin(a);
    }
    for (int i = 0; i < h->nst; i++) {
      mjtNum den = 0;
      int exact = -1;
      for (int j = 0; j < NCHEB; j++) {
        const mjtNum dx = h->st_x[i] - h->cheb_x[j];
        if (dx == 0) exact = j;
        h->interp[i][j] = exact < 0 ? wj[j] / dx : 0;
        den += exact < 0 ? h->interp[i][j] : 0;
      }
      for (int j = 0; j < NCHEB; j++) {
        h->interp[i][j] = exact >= 0 ? (j == exact) : h->interp[i][j] / den;
      }
    }
  }
  if (h->r_tail > h->r_max) h->r_max = h->r_tail;

  // wave components: "none" or groups of five numbers
  //   amplitude [m], omega [rad/s], wavenumber k [rad/m], direction [rad] (toward, from north,
  //   positive toward east), phase [rad]; elevation eta = sum a cos(k (x cos b + y sin b) - w t + e)
  //   over water of depth water_depth (absent or "inf": deep water), k from
  //   omega^2 = g k tanh(k h), checked to 1e-9
  s = mj_getPluginConfig(m, instance, kOtherNames[K_WATER_DEPTH]);
  h->water_depth = INFINITY;
  if (s && *s && !parse_number(s, &h->water_depth, 1))
    return config_error("water_depth", s, "a positive depth [m] or inf");
  if (!(h->water_depth > 0)) return config_error("water_depth", s, "a positive depth [m] or inf");
  h->finite_depth = isfinite(h->water_depth);
  s = mj_getPluginConfig(m, instance, kOtherNames[K_WAVES]);
  if (!s || !*s) return config_error("waves", NULL, "none or groups of five numbers");
  h->nwave = 0;
  h->eta_max = 0;
  if (strcmp(s, "none")) {
    const char* p = s;
    mjtNum vals[5];
    int nv = 0;
    while (1) {
      while (*p == ' ' || *p == '\t' || *p == ',' || *p == ';' || *p == '\n') p++;
      if (!*p) break;
      char* end = NULL;
      double v = strtod(p, &end);
      if (end == p || !isfinite(v)) return config_error("waves", s, "none or groups of five finite numbers");
      p = end;
      vals[nv++] = v;
      if (nv == 5) {
        if (h->nwave >= MAXWAVE) return config_error("waves", "(too many components)", "at most 512 components");
        if (!(vals[0] >= 0 && vals[1] > 0 && vals[2] > 0)) return config_error("waves", s, "amplitude >= 0, omega > 0 and k > 0 in every component");
        mjtNum* w = h->wave[h->nwave++];
        w[0] = vals[0];
        w[1] = vals[1];
        w[2] = vals[2];
        w[3] = cos(vals[3]);
        w[4] = sin(vals[3]);
        w[5] = vals[4];
        w[6] = 1;
        if (h->finite_depth) {
          const mjtNum kh = vals[2] * h->water_depth;
          const mjtNum w2 = c[C_g] * vals[2] * tanh(kh);
          if (!(fabs(w2 - vals[1] * vals[1]) <= 1e-9 * vals[1] * vals[1]))
            return config_error("waves", s, "components whose k satisfies omega^2 = g k tanh(k h) at water_depth");
          w[6] = 1 / (1 - exp(-2 * kh));
        }
        h->eta_max += vals[0];
        nv = 0;
      }
    }
    if (nv) return config_error("waves", s, "none or groups of five numbers");
    h->cheb = 1;
    for (int i = 0; i < h->nwave; i++)
      if (h->wave[i][2] * (h->x_nose - h->x_tail) > CHEB_KL_MAX) h->cheb = 0;
    if (h->nwave && !h->surface) return config_error("waves", s, "none when surface is off (waves need the free surface)");
  }
  return 0;
}

// the terms of each lower-triangle entry of T' Ma T (add_added_mass) that are not identically
// zero, in the order of the double sum over k, l: Ma[3 bi + k][3 bj + l] != 0, and k = i in the
// lower blocks (bi = 1), l = j in the right ones (bj = 1), where the other terms' factor is 0
static void am_terms(Hydro* h) {
  int n = 0;
  for (int I = 0, e = 0; I < 6; I++) {
    const int bi = I / 3, i = I % 3;
    for (int J = 0; J <= I; J++, e++) {
      const int bj = J / 3, j = J % 3;
      h->am_first[e] = n;
      for (int k = 0; k < 3; k++) {
        for (int l = 0; l < 3; l++) {
          const mjtNum ma = h->Ma[3 * bi + k][3 * bj + l];
          if (ma == 0 || (bi == 1 && k != i) || (bj == 1 && l != j)) continue;
          h->am_ma[n] = ma;
          h->am_left[n] = bi == 0 ? 3 * i + k : -1;
          h->am_right[n] = bj == 0 ? 3 * j + l : -1;
          n++;
        }
      }
    }
  }
  h->am_first[21] = n;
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
  if (parse_sea(m, instance, h)) return -1;
  if (find_actuator(m, instance, kOtherNames[K_ACT_STERN], &h->act[0])) return -1;
  if (find_actuator(m, instance, kOtherNames[K_ACT_RUDDER], &h->act[1])) return -1;
  if (find_actuator(m, instance, kOtherNames[K_ACT_THRUST], &h->act[2])) return -1;
  for (int k = 0; k < 2; k++) {
    const int act = h->act[k == 0 ? 0 : 2];
    h->wet_site[k] = m->actuator_trntype[act] == mjTRN_SITE ? m->actuator_trnid[2 * act] : -1;
    const char* key = kOtherNames[k == 0 ? K_FIN_SITE : K_PROP_SITE];
    const char* name = mj_getPluginConfig(m, instance, key);
    if (name && *name) {
      h->wet_site[k] = mj_name2id(m, mjOBJ_SITE, name);
      if (h->wet_site[k] < 0) {
        mju_warning("%s: config key '%s' names site '%s', which the model does not have",
                    PLUGIN_NAME, key, name);
        return -1;
      }
    }
  }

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
  am_terms(h);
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

// f: submerged fraction; shift: move of the centre of buoyancy [m]; a_b: wave acceleration in the
// body frame [m/s^2] (the fins and propeller scale with the wet fractions in h->env)
static void compute_parts(const mjModel* m, const mjData* d, Hydro* h, const mjtNum nu[6],
                          const mjtNum g_b[3], mjtNum frac, const mjtNum shift[3],
                          const mjtNum a_b[3]) {
  const mjtNum f_sub = frac;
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
  const mjtNum Bf = h->f_buoy * c[C_B];  // buoyancy of the wet part, at its weighted centroid
  const mjtNum rB[3] = {h->r_B[0] + shift[0], h->r_B[1] + shift[1], h->r_B[2] + shift[2]};
  mjtNum Wg[3] = {c[C_W] * g_b[0], c[C_W] * g_b[1], c[C_W] * g_b[2]};
  mjtNum Bg[3] = {-Bf * g_b[0], -Bf * g_b[1], -Bf * g_b[2]};
  mjtNum mW[3], mB[3];
  mju_cross(mW, rG, Wg);
  mju_cross(mB, rB, Bg);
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

  // the water's share of the hull: added-mass terms, drag and lift with the submerged fraction,
  // fins and propeller with the wet fraction at their station (f = 1 exactly when submerged)
  const int by_f[] = {P_ADDED_MASS, P_DRAG, P_LIFT, P_TRANSPORT};
  for (int k = 0; k < 4; k++)
    for (int i = 0; i < 6; i++) h->parts[by_f[k]][i] *= f_sub;
  for (int i = 0; i < 6; i++) {
    h->parts[P_FINS][i] *= h->env[E_FIN_WET];
    h->parts[P_PROPULSION][i] *= h->env[E_PROP_WET];
  }

  for (int p = 0; p < NPART; p++) {
    if (!h->enabled[p]) memset(h->parts[p], 0, sizeof(h->parts[p]));
  }

  // wave acceleration: Froude-Krylov (displaced mass rho V_sub = f B / g at the centre of buoyancy)
  // with the hydrostatics, added mass f M_A with the added-mass terms
  memset(h->wave_force, 0, sizeof(h->wave_force));
  if (h->nwave) {
    if (h->enabled[P_HYDROSTATICS]) {
      const mjtNum mfk = Bf / c[C_g];
      mjtNum F[3] = {mfk * a_b[0], mfk * a_b[1], mfk * a_b[2]}, Mo[3];
      mju_cross(Mo, rB, F);
      for (int i = 0; i < 3; i++) {
        h->wave_force[i] += F[i];
        h->wave_force[3 + i] += Mo[i];
      }
    }
    if (h->enabled[P_ADDED_MASS]) {
      for (int i = 0; i < 6; i++)
        h->wave_force[i] += f_sub * (h->Ma[i][0] * a_b[0] + h->Ma[i][1] * a_b[1] + h->Ma[i][2] * a_b[2]);
    }
  }
}

// wave elevation (upward) [m] at NED (xn, ye) and, if v is not NULL, the orbital velocity v and local
// acceleration a (NED) at depth zd below the mean surface: horizontal profile cosh(k (h - zd)) /
// sinh(k h), vertical sinh(k (h - zd)) / sinh(k h), evaluated as (e^{-k zd} +- e^{-k (2h - zd)}) /
// (1 - e^{-2 k h}); both exactly exp(-k zd) in deep water. Above the mean surface the values at
// zd = 0 are used, below the floor those at zd = h.
static mjtNum wave_at(const Hydro* h, mjtNum t, mjtNum xn, mjtNum ye, mjtNum zd, mjtNum v[3],
                      mjtNum a[3]) {
  mjtNum eta = 0;
  if (v) v[0] = v[1] = v[2] = a[0] = a[1] = a[2] = 0;
  mjtNum depth = zd > 0 ? zd : 0;
  if (depth > h->water_depth) depth = h->water_depth;
  for (int i = 0; i < h->nwave; i++) {
    const mjtNum* w = h->wave[i];
    const mjtNum th = w[2] * (xn * w[3] + ye * w[4]) - w[1] * t + w[5];
    const mjtNum c = cos(th);
    eta += w[0] * c;
    if (v) {
      const mjtNum sn = sin(th);
      const mjtNum ez = exp(-w[2] * depth);
      mjtNum ch = ez, sh = ez;
      if (h->finite_depth) {
        const mjtNum eb = exp(-w[2] * (2 * h->water_depth - depth));
        ch = (ez + eb) * w[6];
        sh = (ez - eb) * w[6];
      }
      const mjtNum aw = w[0] * w[1] * ch, aww = aw * w[1];
      const mjtNum av = w[0] * w[1] * sh, avw = av * w[1];
      v[0] += aw * c * w[3];
      v[1] += aw * c * w[4];
      v[2] -= av * sn;
      a[0] += aww * sn * w[3];
      a[1] += aww * sn * w[4];
      a[2] += avw * c;
    }
  }
  return eta;
}

// wet area [m^2] of a circular section of radius r whose centre lies delta [m] below the waterline,
// the section plane's upward direction having vertical component s; *moment: first moment of the
// wet area about the centre along that upward direction [m^3]
static mjtNum section_wet(mjtNum r, mjtNum delta, mjtNum s, mjtNum* moment) {
  *moment = 0;
  if (s < 1e-12) return delta > 0 ? M_PI * r * r : 0;  // section plane horizontal
  const mjtNum t = delta / s;                          // waterline height above the centre
  if (t >= r) return M_PI * r * r;
  if (t <= -r) return 0;
  const mjtNum q = sqrt(r * r - t * t);
  *moment = -(2.0 / 3.0) * q * q * q;
  return M_PI * r * r - (r * r * acos(t / r) - t * q);
}

static mjtNum hull_radius_at(const Hydro* h, mjtNum x) {
  mjtNum xi = h->x_nose - x;
  const mjtNum length = h->x_nose - h->x_tail;
  return myring_radius(h->c, xi < 0 ? 0 : (xi > length ? length : xi));
}

// wet fraction of the hull section at body station x (centre at world height zc, local surface eta)
static mjtNum station_wet(const Hydro* h, mjtNum x, mjtNum zc, mjtNum eta, mjtNum s) {
  mjtNum r = hull_radius_at(h, x), mom;
  if (r <= 0) return eta - zc > 0 ? 1.0 : 0.0;
  return section_wet(r, eta - zc, s, &mom) / (M_PI * r * r);
}

// the sea at the current pose: fills h->env, the wave velocity and acceleration (MuJoCo world) and
// returns the submerged fraction; shift: move of the centre of buoyancy (body frame) [m]
static mjtNum sea_state(const mjModel* m, const mjData* d, Hydro* h, const mjtNum R[9],
                        const mjtNum pos[3], mjtNum shift[3], mjtNum vw_world[3],
                        mjtNum aw_world[3]) {
  mjtNum* e = h->env;
  memset(e, 0, sizeof(h->env));
  shift[0] = shift[1] = shift[2] = 0;
  vw_world[0] = vw_world[1] = vw_world[2] = aw_world[0] = aw_world[1] = aw_world[2] = 0;
  e[E_FRACTION] = 1;
  h->f_buoy = 1;
  e[E_FIN_WET] = 1;
  e[E_PROP_WET] = 1;
  e[E_SURFACE] = h->surface;
  const mjtNum ax[3] = {R[0], R[3], R[6]};  // body x in the world
  const mjtNum up[3] = {R[6], R[7], R[8]};  // world up in the body frame
  const mjtNum s = sqrt(up[1] * up[1] + up[2] * up[2]);
  const mjtNum reach = fabs(h->x_nose) > fabs(h->x_tail) ? fabs(h->x_nose) : fabs(h->x_tail);
  const mjtNum bound = pos[2] + reach * fabs(up[0]) + h->r_max * s;  // above the hull's top
  if (!h->surface) {
    e[E_TOP] = bound;
    return 1;
  }
  const mjtNum t = d->time;
  mjtNum vn[3], an[3];
  e[E_ETA] = wave_at(h, t, pos[0], -pos[1], -pos[2], vn, an);
  for (int i = 0; i < 3; i++) {
    e[E_VW + i] = vn[i];
    e[E_AW + i] = an[i];
  }
  vw_world[0] = vn[0], vw_world[1] = -vn[1], vw_world[2] = -vn[2];
  aw_world[0] = an[0], aw_world[1] = -an[1], aw_world[2] = -an[2];
  if (bound < -h->eta_max - 1e-9) {  // the whole hull lies below the lowest possible surface
    e[E_TOP] = bound + h->eta_max;     // an upper bound of the height above the local surface
    return 1;
  }
  mjtNum V = 0, Vb = 0, mxx = 0, mup = 0, top = -INFINITY;
  int all_wet = 1;
  mjtNum eta_node[NCHEB];
  const int cheb = h->nwave && h->cheb;
  if (cheb) {
    for (int j = 0; j < NCHEB; j++) {
      const mjtNum x = h->cheb_x[j];
      eta_node[j] = wave_at(h, t, pos[0] + x * ax[0], -(pos[1] + x * ax[1]), 0, NULL, NULL);
    }
  }
  for (int i = 0; i < h->nst; i++) {
    const mjtNum x = h->st_x[i], r = h->st_r[i];
    const mjtNum px = pos[0] + x * ax[0], py = pos[1] + x * ax[1], pz = pos[2] + x * ax[2];
    mjtNum eta = 0;
    if (cheb) {
      for (int j = 0; j < NCHEB; j++) eta += h->interp[i][j] * eta_node[j];
    } else if (h->nwave) {
      eta = wave_at(h, t, px, -py, 0, NULL, NULL);
    }
    mjtNum mom;
    const mjtNum area = section_wet(r, eta - pz, s, &mom);
    if (area != M_PI * r * r) all_wet = 0;
    V += area * h->st_w[i];
    Vb += area * h->st_bw[i];
    mxx += area * h->st_bw[i] * x;
    mup += mom * h->st_bw[i];
    const mjtNum ti = pz + r * s - eta;
    if (ti > top) top = ti;
  }
  // the ends of the hull (nose tip, truncated tail) lie beyond the quadrature stations
  const mjtNum ends[2][2] = {{h->x_nose, 0}, {h->x_tail, h->r_tail}};
  for (int k = 0; k < 2; k++) {
    const mjtNum x = ends[k][0];
    const mjtNum px = pos[0] + x * ax[0], py = pos[1] + x * ax[1], pz = pos[2] + x * ax[2];
    const mjtNum eta = h->nwave ? wave_at(h, t, px, -py, 0, NULL, NULL) : 0;
    const mjtNum ti = pz + ends[k][1] * s - eta;
    if (ti > top) top = ti;
  }
  e[E_TOP] = top;
  // fins and propeller: the wet fraction of the hull section at their site's station (wet_site)
  for (int k = 0; k < 2; k++) {
    if (h->wet_site[k] < 0) continue;
    const mjtNum* sp = d->site_xpos + 3 * h->wet_site[k];
    const mjtNum x = ax[0] * (sp[0] - pos[0]) + ax[1] * (sp[1] - pos[1]) + ax[2] * (sp[2] - pos[2]);
    const mjtNum px = pos[0] + x * ax[0], py = pos[1] + x * ax[1], pz = pos[2] + x * ax[2];
    const mjtNum eta = h->nwave ? wave_at(h, t, px, -py, 0, NULL, NULL) : 0;
    e[k == 0 ? E_FIN_WET : E_PROP_WET] = station_wet(h, x, pz, eta, s);
  }
  if (all_wet) return 1;
  e[E_FRACTION] = V / h->V0;
  h->f_buoy = Vb / h->V0;
  if (Vb > 0) {
    // the weighted centroid of the wet part, less x_B (body frame)
    shift[0] = mxx / Vb - h->r_B[0];
    if (s >= 1e-12) {
      shift[1] = mup / Vb * up[1] / s;
      shift[2] = mup / Vb * up[2] / s;
    }
  }
  return e[E_FRACTION];
}

// add T' Ma T to the lower triangle of d->M; T = blockdiag(R', I)
static void add_added_mass(const mjModel* m, mjData* d, Hydro* h, const mjtNum R[9], mjtNum f) {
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
  // entry (I, J) of the generalized added mass, I >= J, with I = 3 bi + i and J = 3 bj + j in the
  // blocks [[R A11 R', R A12], [A21 R', A22]]: the sum over k, l of left (f Ma[3 bi + k][3 bj + l])
  // right, left = R[i][k] (bi = 0) or 1 (bi = 1, k = i), right = R[j][l] (bj = 0) or 1 (l = j);
  // only its terms that are not identically zero (am_terms), in the same order and with the same
  // operations: the same number bit for bit (a zero term adds +-0 to a sum that starts at +0 and so
  // is never -0; a factor 1 multiplies exactly)
  for (int I = 0, e = 0; I < 6; I++) {
    for (int J = 0; J <= I; J++, e++) {
      mjtNum s = 0;
      for (int t = h->am_first[e]; t < h->am_first[e + 1]; t++) {
        mjtNum x = f * h->am_ma[t];
        if (h->am_left[t] >= 0) x = R[h->am_left[t]] * x;
        if (h->am_right[t] >= 0) x = x * R[h->am_right[t]];
        s += x;
      }
      d->M[h->Madr[I][J]] += s;
      h->lastM[e] = d->M[h->Madr[I][J]];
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
  // the sea: submerged fraction, centre-of-buoyancy move, wave velocity and acceleration
  mjtNum shift[3], vw[3], aw[3];
  const mjtNum f = sea_state(m, d, h, R, d->xpos + 3 * h->body, shift, vw, aw);
  if (h->nwave) {
    for (int i = 0; i < 3; i++) vrel_w[i] -= vw[i];
  }
  mjtNum a_b[3];
  mju_mulMatTVec3(a_b, R, aw);
  mjtNum nu[6];
  mju_mulMatTVec3(nu, R, vrel_w);
  nu[3] = qvel[3];
  nu[4] = qvel[4];
  nu[5] = qvel[5];
  const mjtNum down_w[3] = {0, 0, -1};
  mjtNum g_b[3];
  mju_mulMatTVec3(g_b, R, down_w);

  applied_values(m, d, instance, h);
  compute_parts(m, d, h, nu, g_b, f, shift, a_b);

  mjtNum tau[6] = {0};
  for (int p = 0; p < NPART; p++)
    for (int i = 0; i < 6; i++) tau[i] += h->parts[p][i];
  if (h->nwave)
    for (int i = 0; i < 6; i++) tau[i] += h->wave_force[i];
  mjtNum f_w[3];
  mju_mulMatVec3(f_w, R, tau);
  mjtNum* qfrc = d->qfrc_passive + h->dofadr;
  for (int i = 0; i < 3; i++) {
    qfrc[i] += f_w[i];
    qfrc[3 + i] += tau[3 + i];
  }
  if (h->enabled[P_ADDED_MASS]) add_added_mass(m, d, h, R, f);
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
    for (int i = 0; i < 6; i++) out[6 * NPART + 3 + i] = h->wave_force[i];
    for (int i = 0; i < NENV; i++) out[6 * NPART + 9 + i] = h->env[i];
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

// ---------------------------------------------------------------------------------------------
// the batch engine's end-of-period state read (auv_env/plants/batched.py, MujocoBatch.advance), in C:
// for each of n runs, the state vector of run i (nvec numbers of mjtState spec) set on d, mj_forward,
// then its free joint's qacc (6 from dof qacc_adr), the rotation matrix of body `body` (9) and nsens
// numbers of sensordata from sens_adr copied to row i of the outputs. The same MuJoCo calls in the
// same order as the Python loop it replaces, so the same numbers bit for bit. Returns the number of
// rows read (n), or -1 on a bad argument. Exported for ctypes; not part of the plugin interface.
int auv_forward_rows(const mjModel* m, mjData* d, int n, const mjtNum* state, int spec, int nvec,
                     int qacc_adr, int body, int sens_adr, int nsens, mjtNum* qacc, mjtNum* xmat,
                     mjtNum* sens) {
  if (!m || !d || n < 0 || nvec != mj_stateSize(m, (unsigned int)spec)) return -1;
  if (qacc_adr < 0 || qacc_adr + 6 > m->nv || body < 0 || body >= m->nbody) return -1;
  if (sens_adr < 0 || nsens < 0 || sens_adr + nsens > m->nsensordata) return -1;
  for (int i = 0; i < n; i++) {
    mj_setState(m, d, state + (size_t)i * nvec, (unsigned int)spec);
    mj_forward(m, d);
    memcpy(qacc + 6 * (size_t)i, d->qacc + qacc_adr, 6 * sizeof(mjtNum));
    memcpy(xmat + 9 * (size_t)i, d->xmat + 9 * body, 9 * sizeof(mjtNum));
    memcpy(sens + (size_t)nsens * i, d->sensordata + sens_adr, nsens * sizeof(mjtNum));
  }
  return n;
}

int auv_state_rows(int n, const double* phys, int stride, int t_col, int q_col, int v_col,
                   const double* qacc, const double* xmat, double* out);

// the batch engine's period (auv_env/plants/batched.py, MujocoBatch.advance) in one C call, for each
// of n runs: what mujoco.rollout does for one trajectory on (ms, ds), then what the end-of-period read
// does on (mf, df) and the state's conversion to the paper's frames (auv_state_rows).
// The rollout part: ds's qfrc_applied and xfrc_applied cleared (once), the mocap bodies and active
// equalities of ms's defaults, the full-physics state phys[i] set, the warm start and the warning
// counters cleared, then nstep times: control[i][j] (spec control_spec) set and mj_step, stopping at
// the first warning. status[i] is then 1 for a run stopped by a warning, with a bad-state warning
// (MuJoCo's reset: in a run's first period its clock still reads right) or whose clock is not its
// start time plus dt added nstep times; 2 for a non-finite end state; nothing of these runs is
// written. A good run's end state replaces phys[i], its last control vector goes to last_ctrl[i], and
// both are set on df for mj_forward on mf; row i of out (out_stride numbers) then gets the 26 numbers
// of auv_state_rows from the end state, the free joint's qacc (6 from qacc_adr) and the rotation matrix
// of body `body`, then the nsens numbers of sensordata from sens_adr, then the 9 env.* signals of
// env_signals (batched.py; the environment block at env_adr of the sensor numbers, weight[i] and
// buoyancy[i], no floor contact). status[i] is 4 for a written run whose speed or rate is above
// max_speed or max_rate (2, nothing written, where auv_state_rows refuses the row). phys may be the
// caller's own state table: a row is read before it is written. The same MuJoCo calls in the
// same order as the rollout and the read it replaces, so the same numbers bit for bit. Returns n, or
// -1 on a bad argument. Exported for ctypes; not part of the plugin interface.
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("fp-contract=off")))
#endif
int auv_advance_rows(const mjModel* ms, mjData* ds, const mjModel* mf, mjData* df, int n, int nstep,
                     double dt, mjtNum* phys, const mjtNum* control, int control_spec,
                     mjtNum* last_ctrl, int t_col, int q_col, int v_col, int qacc_adr, int body,
                     int sens_adr, int nsens, int env_adr, const double* weight,
                     const double* buoyancy, double max_speed, double max_rate, double* out,
                     int out_stride, int* status) {
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif
  const unsigned int full = mjSTATE_FULLPHYSICS, cspec = (unsigned int)control_spec;
  if (!ms || !ds || !mf || !df || n < 0 || nstep < 1) return -1;
  const int nstate = mj_stateSize(ms, full), nctrl = mj_stateSize(ms, cspec);
  if (nstate != mj_stateSize(mf, full) || nctrl != mj_stateSize(mf, cspec) || ms->nv != mf->nv) return -1;
  if (t_col < 0 || t_col >= nstate || q_col < 0 || q_col + 7 > nstate || v_col < 0 || v_col + 6 > nstate)
    return -1;
  if (qacc_adr < 0 || qacc_adr + 6 > mf->nv || body < 0 || body >= mf->nbody) return -1;
  if (sens_adr < 0 || nsens < 0 || sens_adr + nsens > mf->nsensordata) return -1;
  if (env_adr < 0 || env_adr + 7 > nsens || out_stride < 26 + nsens + 9) return -1;
  mjtNum* end = (mjtNum*)malloc(sizeof(mjtNum) * (size_t)nstate);
  if (!end) return -1;
  if (!(cspec & mjSTATE_CTRL)) mju_zero(ds->ctrl, ms->nu);
  if (!(cspec & mjSTATE_QFRC_APPLIED)) mju_zero(ds->qfrc_applied, ms->nv);
  if (!(cspec & mjSTATE_XFRC_APPLIED)) mju_zero(ds->xfrc_applied, 6 * ms->nbody);
  for (int i = 0; i < n; i++) {
    mjtNum* row = phys + (size_t)i * nstate;
    const mjtNum* ctl = control + (size_t)i * nstep * nctrl;
    for (int b = 0; b < ms->nbody; b++) {
      const int id = ms->body_mocapid[b];
      if (id < 0) continue;
      if (!(cspec & mjSTATE_MOCAP_POS)) mju_copy3(ds->mocap_pos + 3 * id, ms->body_pos + 3 * b);
      if (!(cspec & mjSTATE_MOCAP_QUAT)) mju_copy4(ds->mocap_quat + 4 * id, ms->body_quat + 4 * b);
    }
    if (!(cspec & mjSTATE_EQ_ACTIVE))
      for (int e = 0; e < ms->neq; e++) ds->eq_active[e] = ms->eq_active0[e];
    mj_setState(ms, ds, row, full);
    mju_zero(ds->qacc_warmstart, ms->nv);
    for (int w = 0; w < mjNWARNING; w++) ds->warning[w].number = 0;
    double t_end = row[t_col];
    int warned = 0;
    for (int j = 0; j < nstep; j++) {
      t_end += dt;  // the clock as MuJoCo advances it, one addition per step
      for (int w = 0; w < mjNWARNING; w++) warned |= ds->warning[w].number != 0;
      if (warned) continue;
      mj_setState(ms, ds, ctl + (size_t)j * nctrl, cspec);
      mj_step(ms, ds);
    }
    warned |= ds->warning[mjWARN_BADQPOS].number || ds->warning[mjWARN_BADQVEL].number ||
              ds->warning[mjWARN_BADQACC].number;
    mj_getState(ms, ds, end, full);
    int finite = 1;
    for (int k = 0; k < nstate; k++) finite &= isfinite(end[k]) != 0;
    status[i] = (warned || end[t_col] != t_end) ? 1 : (finite ? 0 : 2);
    if (status[i]) continue;
    const mjtNum* last = ctl + (size_t)(nstep - 1) * nctrl;
    mj_setState(mf, df, end, full);
    mj_setState(mf, df, last, cspec);
    mj_forward(mf, df);
    double srow[26];
    if (auv_state_rows(1, end, nstate, t_col, q_col, v_col, df->qacc + qacc_adr, df->xmat + 9 * body, srow) != 1) {
      status[i] = 2;  // an attitude that is not finite: nothing of the run written
      continue;
    }
    memcpy(row, end, sizeof(mjtNum) * (size_t)nstate);
    memcpy(last_ctrl + (size_t)i * nctrl, last, sizeof(mjtNum) * (size_t)nctrl);
    double* o = out + (size_t)i * out_stride;
    const double* sens = df->sensordata + sens_adr;
    memcpy(o, srow, sizeof srow);
    memcpy(o + 26, sens, sizeof(double) * (size_t)nsens);
    const double* raw = sens + env_adr;
    const double surface = raw[0], frac = raw[1], eta = raw[2], top = raw[3];
    const double wgt = weight[i], buoy = buoyancy[i];
    const int broached = surface != 0 && top > 0;
    const int floating = broached && buoy > wgt && (1 - frac) * buoy >= 0.5 * (buoy - wgt);
    double* env = o + 26 + nsens;
    env[0] = eta, env[1] = frac, env[2] = top, env[3] = broached, env[4] = floating, env[5] = 0.0;
    env[6] = raw[4], env[7] = raw[5], env[8] = raw[6];
    const double* qv = end + v_col;
    double speed = 0, rate = 0;
    for (int k = 0; k < 3; k++) {
      speed = fabs(qv[k]) > speed ? fabs(qv[k]) : speed;
      rate = fabs(qv[3 + k]) > rate ? fabs(qv[3 + k]) : rate;
    }
    if (speed > max_speed || rate > max_rate) status[i] = 4;
  }
  free(end);
  return n;
}

// the batch engine's state read in the paper's frames (auv_env/core/frames.py, state_rows, for
// auv_env/plants/batched.py, MujocoBatch._read), in C: for each of n runs, from its full-physics state
// row (time at column t_col, the free joint's qpos at q_col and qvel at v_col, `stride` numbers a row),
// its free joint's qacc (6) and the body's rotation matrix (9), the 26 numbers of frames.state_row:
// t, NED position, ZYX Euler angles, SNAME body velocities and their derivatives, NED velocity and the
// body-to-NED quaternion with w >= 0. The same operations in the same order as state_rows (numpy's
// element-wise + - * on doubles, the angles by the C library's atan2 and asin, as Python's math calls
// them for finite arguments), so the same numbers bit for bit; contraction to fused multiply-adds is
// off for this function. Returns n, or -1 where an angle's argument is not finite in some row (the
// caller then computes every row in Python, whose math decides those cases) or on a bad argument.
// Exported for ctypes; not part of the plugin interface.
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("fp-contract=off")))
#endif
int auv_state_rows(int n, const double* phys, int stride, int t_col, int q_col, int v_col,
                   const double* qacc, const double* xmat, double* out) {
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif
  if (n < 0 || t_col < 0 || q_col < 0 || v_col < 0) return -1;
  if (t_col >= stride || q_col + 7 > stride || v_col + 6 > stride) return -1;
  for (int i = 0; i < n; i++) {
    const double* ph = phys + (size_t)i * stride;
    const double* qp = ph + q_col;
    const double* qv = ph + v_col;
    const double* qa = qacc + 6 * (size_t)i;
    const double* r = xmat + 9 * (size_t)i;
    double* o = out + 26 * (size_t)i;
    const double vx = qv[0], vy = qv[1], vz = qv[2], p = qv[3], q = qv[4], rr = qv[5];
    const double ax = qa[0], ay = qa[1], az = qa[2];
    const double u = r[0] * vx + r[3] * vy + r[6] * vz;
    const double v = r[1] * vx + r[4] * vy + r[7] * vz;
    const double w = r[2] * vx + r[5] * vy + r[8] * vz;
    const double ud = r[0] * ax + r[3] * ay + r[6] * az - (q * w - rr * v);
    const double vd = r[1] * ax + r[4] * ay + r[7] * az - (rr * u - p * w);
    const double wd = r[2] * ax + r[5] * ay + r[8] * az - (p * v - q * u);
    const double qw = qp[3], qx = qp[4], qy = qp[5], qz = qp[6];
    const int flip = -qx < 0;  // state_row's "if nw < 0": the sign with w >= 0
    const double nw = flip ? qx : -qx, nx = flip ? -qw : qw;
    const double ny = flip ? qz : -qz, nz = flip ? -qy : qy;
    const double a1 = 2 * (nw * nx + ny * nz), b1 = 1 - 2 * (nx * nx + ny * ny);
    const double s = 2 * (nw * ny - nz * nx);
    const double a3 = 2 * (nw * nz + nx * ny), b3 = 1 - 2 * (ny * ny + nz * nz);
    if (!isfinite(a1) || !isfinite(b1) || !isfinite(s) || !isfinite(a3) || !isfinite(b3)) return -1;
    const double c = s > 1.0 ? 1.0 : (s < -1.0 ? -1.0 : s);
    o[0] = ph[t_col];
    o[1] = qp[0], o[2] = -qp[1], o[3] = -qp[2];
    o[4] = atan2(a1, b1), o[5] = asin(c), o[6] = atan2(a3, b3);
    o[7] = u, o[8] = v, o[9] = w, o[10] = p, o[11] = q, o[12] = rr;
    o[13] = ud, o[14] = vd, o[15] = wd, o[16] = qa[3], o[17] = qa[4], o[18] = qa[5];
    o[19] = vx, o[20] = -vy, o[21] = -vz;
    o[22] = nw, o[23] = nx, o[24] = ny, o[25] = nz;
  }
  return n;
}

// the C library's atan2, asin, sin, cos and tanh element by element over arrays (auv_env/core/libm.py):
// out[i] = f(a[i]) (atan2: f(a[i], b[i])) where every argument is finite, NaN elsewhere; the caller
// recomputes with Python's math any element whose arguments are not finite or whose result is NaN,
// so this only takes the path on which Python's math calls the same libm function directly (the
// same bits). Returns n, or -1 for an unknown function code. Exported for ctypes.
int auv_libm_rows(int fn, int n, const double* a, const double* b, double* out) {
  if (fn < 0 || fn > 4 || n < 0) return -1;
  for (int i = 0; i < n; i++) {
    const double x = a[i];
    if (!isfinite(x) || (fn == 0 && !isfinite(b[i]))) {
      out[i] = NAN;
      continue;
    }
    switch (fn) {
      case 0: out[i] = atan2(x, b[i]); break;
      case 1: out[i] = asin(x); break;
      case 2: out[i] = sin(x); break;
      case 3: out[i] = cos(x); break;
      default: out[i] = tanh(x); break;
    }
  }
  return n;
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
