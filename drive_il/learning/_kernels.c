/* A driving student's decision as one C call: sensor array in, head outputs or meta-action out.
 *
 * Why C: inside the roll-out loop every decision finds cold caches (the simulator ran in between),
 * and a decision is a few thousand multiply-adds. Measured serially on the default scenario's final
 * student (lane slots held over one frame, MLP 128x128, safety veto), validation seeds 200000-200005,
 * mean per decision: numba's compiled kernels 19.6 us (of which 8.6 us was numba's dispatch of seven
 * arguments: an empty numba function with them cost that much), a ctypes call into the same C code
 * 31 us, this extension 13.7 us. This object holds the weights and the memory of the last frames
 * itself, so a call passes one argument.
 *
 * What it computes is what drive_il.learning.features.lane_slots, .hold and the batch MLP compute, in
 * the same order: the lane-slot features in double precision, then float32 matrix products summed
 * input by input (BLAS may round differently in the last bit; the tests check that the driving path
 * and the batch path choose the same actions).
 *
 * Layouts (drive_il/learning/kernels.py packs them):
 * - flat: float32, every layer's (in, out) weight matrix, row-major, then its (out,) bias, layer after
 *   layer, the normalisation folded into the first layer;
 * - dims: int64 (layers + 1,): the input width, the hidden widths, the output width;
 * - half_bands: 0 for the raw sensor array, else the lane slots cover that many lanes on each side
 *   (drive_il.learning.features.SlotLayout), with lateral (the approach speed per slot) and memory
 *   (the frames the slots are held over, 0 to MAX_MEMORY);
 * - actions: the number of meta-actions (the outputs are that many logits, then as many collision
 *   logits with a safety head), or 0 for a continuous student;
 * - choices: with actions > 0, a tuple of what choose() returns for each meta-action index;
 * - members: how many networks of these dims flat holds, one after another (an ensemble, meta-actions
 *   only); their outputs are combined as drive_il.learning.veto.combine_members does;
 * - aligned: remembered frames are read in the lanes of the current one (features.lane_shift);
 * - tracked: the slots read the object list of features.track over the remembered frames and this one,
 *   instead of holding them (same arithmetic, in double precision, in the same order);
 * - risk_max: an ensemble's collision logits are its members' highest, not the logit of their mean
 *   probability (EnsembleVeto.MAX: any member vetoes);
 * - limits: float64 bytes, one collision-logit limit per meta-action (veto.veto's per-action
 *   thresholds); without them every action's limit is risk_limit.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define EGO_FEATURES 5
#define PER_SLOT 5 /* without the lateral approach speed */
#define MAX_HALF_BANDS 2
#define MAX_SLOTS (2 * (2 * MAX_HALF_BANDS + 1))
#define MAX_SLOT_INPUTS (EGO_FEATURES + (PER_SLOT + 1) * MAX_SLOTS)
#define ROW 5 /* kinematics: presence, x, y, vx, vy */
#define MAX_ACTIONS 16 /* an ensemble's meta-actions */
#define LANE_WIDTH_M 4.0
#define NO_GAP_M 100.0
#define CAR_LENGTH_M 5.0
#define MAX_MEMORY 4
#define MAX_ROWS 65 /* the ego and the kinematics sensor's at most 64 vehicles */
#define MAX_MEMBERS 8
#define MAX_LAYERS 16
#define TRACK_PERIOD_S 1.0 /* features.TRACK_PERIOD_S, GATE_DX_M, GATE_DY_M */
#define GATE_DX_M 6.0
#define GATE_DY_M 3.0
#define MAX_TRACKS ((MAX_ROWS - 1) * (MAX_MEMORY + 1))

typedef struct {
    PyObject_HEAD
    float *flat;
    Py_ssize_t flat_len;
    long long dims[MAX_LAYERS + 1];
    int layers;
    int half_bands, lateral, memory_frames, aligned, tracked, slot_inputs, risk_max;
    int actions, members;
    double risk_limit;
    double limits[MAX_ACTIONS]; /* each action's collision-logit limit: risk_limit, or the limits argument's */
    float *combined; /* an ensemble's combined outputs */
    PyObject *choices;
    float *scratch; /* two buffers of the widest layer */
    long long widest;
    /* the last frames as observed, most recent first, and their rows (0: not seen yet) */
    float memory[MAX_MEMORY][MAX_ROWS * ROW];
    Py_ssize_t memory_rows[MAX_MEMORY];
    double *track_cost; /* tracked: a (tracks, rows - 1) cost matrix, MAX_TRACKS * (MAX_ROWS - 1) doubles */
} Kernel;

/* current[:slot_inputs] <- the ego row and lane slots of one (rows, 5) observation, every car's band less
 * shift (whole lanes: an earlier frame read in a later frame's lanes). Slot k is band k / 2 - half_bands,
 * ahead when k is even. */
static void slot_features(const Kernel *self, const float *obs, Py_ssize_t rows, double shift, double *current) {
    const int half = self->half_bands, slots = 2 * (2 * half + 1), per = PER_SLOT + self->lateral;
    double centre[MAX_SLOTS], closing[MAX_SLOTS], approach[MAX_SLOTS];
    for (int k = 0; k < slots; k++) {
        centre[k] = INFINITY;
        closing[k] = approach[k] = 0.0;
    }
    for (Py_ssize_t r = 1; r < rows; r++) {
        const float *o = obs + ROW * r;
        if ((double)o[0] <= 0.5) continue;
        double dx = o[1], dy = o[2], band = rint(dy / LANE_WIDTH_M) - shift, dvx = o[3], dvy = o[4];
        if (!(band >= -half && band <= half)) continue; /* NaN too */
        int k = 2 * ((int)band + half) + (dx > 0.0 ? 0 : 1);
        double distance = dx > 0.0 ? dx : -dx, closes = dx > 0.0 ? -dvx : dvx;
        if (distance < centre[k]) {
            centre[k] = distance;
            closing[k] = closes;
            approach[k] = -(dy > 0.0 ? 1.0 : (dy < 0.0 ? -1.0 : 0.0)) * dvy;
        }
    }
    for (int i = 0; i < EGO_FEATURES; i++) current[i] = obs[i];
    for (int k = 0; k < slots; k++) {
        double *s = current + EGO_FEATURES + per * k;
        if (centre[k] == INFINITY) {
            s[0] = NO_GAP_M;
            for (int j = 1; j < per; j++) s[j] = 0.0;
            continue;
        }
        double gap = centre[k] - CAR_LENGTH_M, closes = closing[k];
        s[0] = gap;
        s[1] = closes;
        s[2] = (closes > 0.0 ? closes : 0.0) / (gap > 0.5 ? gap : 0.5);
        s[3] = gap > 0.0 ? 1.0 / (1.0 + gap) : 1.0;
        s[4] = gap >= 0.0 ? 0.0 : (gap <= -CAR_LENGTH_M ? 1.0 : -gap / CAR_LENGTH_M);
        if (self->lateral) s[5] = approach[k];
    }
}

/* The ego's lateral position across the road [m], its lateral speed [m/s] and its road's lane count, from
 * a frame's ego row (features._ego_lateral). */
static void ego_lateral(const float *ego, double *y, double *vy, double *lanes) {
    *y = LANE_WIDTH_M * (double)ego[0] + (double)ego[2];
    *vy = (double)ego[1] * (double)ego[3];
    *lanes = (double)ego[0] + (double)ego[4];
}

/* out[(1 + (rows - 1) * n) * ROW] <- features.track of the n (rows, 5) frames, oldest first: the last
 * frame's ego row, then one row per track (presence 1) or an empty row. */
static void track_frames(const Kernel *self, const float *const *frames, int n, Py_ssize_t rows, float *out) {
    const Py_ssize_t K = rows - 1, cap = K * n;
    double x[MAX_TRACKS], y[MAX_TRACKS], vx[MAX_TRACKS], vy[MAX_TRACKS];
    char alive[MAX_TRACKS], taken[MAX_ROWS];
    double *cost = self->track_cost;
    for (Py_ssize_t t = 0; t < cap; t++) {
        alive[t] = 0;
        x[t] = y[t] = vx[t] = vy[t] = 0.0;
    }
    for (Py_ssize_t k = 0; k < K; k++) {
        const float *o = frames[0] + ROW * (k + 1);
        alive[k] = (double)o[0] > 0.5;
        x[k] = o[1], y[k] = o[2], vx[k] = o[3], vy[k] = o[4];
    }
    for (int f = 1; f < n; f++) {
        const float *now = frames[f], *then = frames[f - 1];
        double dt = 0.0; /* 0 s where the frame equals the one before (-0.0 equals 0.0, NaN equals NaN) */
        for (Py_ssize_t i = 0; i < rows * ROW; i++)
            if (now[i] != then[i] && !(isnan(now[i]) && isnan(then[i]))) dt = TRACK_PERIOD_S;
        double y_then, vy_then, lanes_then, y_now, vy_now, lanes_now, lateral = 0.0;
        ego_lateral(then, &y_then, &vy_then, &lanes_then);
        ego_lateral(now, &y_now, &vy_now, &lanes_now);
        if (lanes_now == lanes_then && (double)now[0] != (double)then[0])
            lateral = dt * (0.5 * (vy_then + vy_now)) - (y_now - y_then);
        for (Py_ssize_t t = 0; t < cap; t++)
            for (Py_ssize_t k = 0; k < K; k++) {
                const float *d = now + ROW * (k + 1);
                double c = INFINITY;
                if (alive[t] && (double)d[0] > 0.5) {
                    double ex = (x[t] + dt * (0.5 * (vx[t] + (double)d[3])) - (double)d[1]) / GATE_DX_M;
                    double ey = (y[t] + dt * (0.5 * (vy[t] + (double)d[4])) + lateral - (double)d[2]) / GATE_DY_M;
                    double e = ex * ex + ey * ey;
                    if (e <= 1.0) c = e;
                }
                cost[t * K + k] = c;
            }
        const double speed_change = dt > 0.0 ? (double)now[1] - (double)then[1] : 0.0; /* the ego's [m/s] */
        for (Py_ssize_t t = 0; t < cap; t++) { /* coast: the other car keeps its speed, the ego's changed */
            if (alive[t]) {
                const double coast_vx = vx[t] - speed_change;
                x[t] = x[t] + dt * (0.5 * (vx[t] + coast_vx));
                y[t] = y[t] + dt * vy[t] + lateral; /* numpy's mean of vy and vy: vy exactly */
                vx[t] = coast_vx;
            } else {
                x[t] = y[t] = 0.0;
            }
        }
        for (Py_ssize_t k = 0; k < K; k++) taken[k] = 0;
        for (Py_ssize_t pass = 0; pass < K; pass++) { /* greedy: the smallest cost first, ties to the first */
            Py_ssize_t best = 0;
            for (Py_ssize_t i = 1; i < cap * K; i++)
                if (cost[i] < cost[best]) best = i;
            if (!(cost[best] < INFINITY)) break;
            const Py_ssize_t t = best / K, k = best % K;
            const float *d = now + ROW * (k + 1);
            x[t] = d[1], y[t] = d[2], vx[t] = d[3], vy[t] = d[4];
            taken[k] = 1;
            for (Py_ssize_t j = 0; j < K; j++) cost[t * K + j] = INFINITY;
            for (Py_ssize_t i = 0; i < cap; i++) cost[i * K + k] = INFINITY;
        }
        for (Py_ssize_t k = 0; k < K; k++) { /* a detection without a track starts one in the first free row */
            const float *d = now + ROW * (k + 1);
            if (!((double)d[0] > 0.5) || taken[k]) continue;
            Py_ssize_t free = 0;
            while (free < cap && alive[free]) free++;
            if (free == cap) continue;
            alive[free] = 1;
            x[free] = d[1], y[free] = d[2], vx[free] = d[3], vy[free] = d[4];
        }
    }
    memcpy(out, frames[n - 1], ROW * sizeof(float));
    for (Py_ssize_t t = 0; t < cap; t++) {
        float *o = out + ROW * (t + 1);
        o[0] = alive[t] ? 1.0f : 0.0f;
        o[1] = alive[t] ? (float)x[t] : 0.0f;
        o[2] = alive[t] ? (float)y[t] : 0.0f;
        o[3] = alive[t] ? (float)vx[t] : 0.0f;
        o[4] = alive[t] ? (float)vy[t] : 0.0f;
    }
}

/* Remember obs as the most recent frame, the older ones shifted back. */
static void remember(Kernel *self, const float *obs, Py_ssize_t rows) {
    for (int m = self->memory_frames - 1; m > 0; m--) {
        memcpy(self->memory[m], self->memory[m - 1], sizeof self->memory[m]);
        self->memory_rows[m] = self->memory_rows[m - 1];
    }
    if (self->memory_frames > 0) {
        memcpy(self->memory[0], obs, rows * ROW * sizeof(float));
        self->memory_rows[0] = rows;
    }
}

/* x[:slot_inputs] <- the lane slots of the tracked object list over the remembered frames of obs's rows
 * (the oldest first; an episode's tracks start at its first frame) and obs; then obs is remembered. */
static void tracked_slots(Kernel *self, const float *obs, Py_ssize_t rows, float *x) {
    const float *frames[MAX_MEMORY + 1];
    int n = 0;
    for (int m = self->memory_frames - 1; m >= 0; m--)
        if (self->memory_rows[m] == rows) frames[n++] = self->memory[m];
        else n = 0; /* not seen yet (or another sensor's): no older frame is used either */
    frames[n++] = obs;
    float tracked[(1 + MAX_TRACKS) * ROW];
    double slots[MAX_SLOT_INPUTS];
    track_frames(self, frames, n, rows, tracked);
    slot_features(self, tracked, 1 + (rows - 1) * n, 0.0, slots);
    for (int i = 0; i < self->slot_inputs; i++) x[i] = (float)slots[i];
    remember(self, obs, rows);
}

/* x[:slot_inputs] <- the lane slots of one (rows, 5) observation, held: a slot keeps the reading of
 * whichever remembered frame saw its car closest (ties: the more recent). Remembered frames are kept raw
 * and re-slotted each call, aligned by the ego's lane change since (the change in lanes_left, column 0 of
 * the ego row, while lanes_left + lanes_right is unchanged) when self->aligned; then this frame is remembered, the older ones shifted back. */
static void lane_slots(Kernel *self, const float *obs, Py_ssize_t rows, float *x) {
    const int half = self->half_bands, slots = 2 * (2 * half + 1), per = PER_SLOT + self->lateral;
    const int n = self->slot_inputs;
    double best[MAX_SLOT_INPUTS], frame[MAX_SLOT_INPUTS];
    slot_features(self, obs, rows, 0.0, best);
    for (int m = 0; m < self->memory_frames; m++) {
        const float *earlier = self->memory[m];
        if (self->memory_rows[m] == 0) break; /* not seen yet: neither is any older frame */
        double shift = 0.0; /* features.lane_shift: only while the road keeps its lane count */
        if (self->aligned && (double)obs[0] + (double)obs[4] == (double)earlier[0] + (double)earlier[4])
            shift = (double)obs[0] - (double)earlier[0];
        slot_features(self, earlier, self->memory_rows[m], shift, frame);
        for (int k = 0; k < slots; k++) {
            int o = EGO_FEATURES + per * k;
            if (frame[o] < best[o]) memcpy(best + o, frame + o, per * sizeof(double));
        }
    }
    for (int i = 0; i < n; i++) x[i] = (float)best[i];
    remember(self, obs, rows);
}

/* One network's head outputs for input x (tanh between layers, none after the last), its layers at p;
 * returns where they are. */
static const float *mlp_at(const Kernel *self, const float *p, const float *x) {
    const float *h = x;
    float *y = self->scratch;
    for (int l = 0; l < self->layers; l++) {
        long long n_in = self->dims[l], n_out = self->dims[l + 1];
        const float *w = p;
        p += n_in * n_out;
        memcpy(y, p, n_out * sizeof(float));
        p += n_out;
        for (long long i = 0; i < n_in; i++) {
            const float hi = h[i], *row = w + i * n_out;
            for (long long j = 0; j < n_out; j++) y[j] += hi * row[j];
        }
        if (l < self->layers - 1)
            for (long long j = 0; j < n_out; j++) y[j] = tanhf(y[j]);
        h = y;
        y = (y == self->scratch) ? self->scratch + self->widest : self->scratch;
    }
    return h;
}

/* The head outputs for input x: the one network's, or the ensemble's combined in double precision
 * (logits: the log of the members' mean softmax; collision logits: the logit of their mean sigmoid,
 * log(sum p) - log(sum (1 - p)) with 1 - p computed as the sigmoid of -s; with risk_max, the highest). */
static const float *mlp(const Kernel *self, const float *x) {
    if (self->members == 1) return mlp_at(self, self->flat, x);
    const int a_n = self->actions;
    const long long n_out = self->dims[self->layers];
    const Py_ssize_t per_member = self->flat_len / self->members;
    double prob[2 * MAX_ACTIONS] = {0}, away[MAX_ACTIONS] = {0};
    float highest[MAX_ACTIONS] = {0};
    for (int m = 0; m < self->members; m++) {
        const float *out = mlp_at(self, self->flat + m * per_member, x);
        double top = out[0], total = 0.0;
        for (int k = 1; k < a_n; k++)
            if (out[k] > top) top = out[k];
        for (int k = 0; k < a_n; k++) total += exp((double)out[k] - top);
        const double lse = top + log(total);
        for (int k = 0; k < a_n; k++) prob[k] += exp((double)out[k] - lse);
        for (long long k = a_n; k < n_out; k++) {
            prob[k] += 1.0 / (1.0 + exp(-(double)out[k]));
            away[k - a_n] += 1.0 / (1.0 + exp((double)out[k]));
            if (m == 0 || out[k] > highest[k - a_n]) highest[k - a_n] = out[k];
        }
    }
    for (int k = 0; k < a_n; k++) self->combined[k] = (float)(log(prob[k]) - log((double)self->members));
    for (long long k = a_n; k < n_out; k++) self->combined[k] = (float)(log(prob[k]) - log(away[k - a_n]));
    if (self->risk_max) /* the most cautious member's collision logit */
        for (long long k = a_n; k < n_out; k++) self->combined[k] = highest[k - a_n];
    return self->combined;
}

/* The best logit among actions whose collision logit is <= their limit; when all are vetoed, the least
 * risky; the first of equal values wins, as in argmax. */
static int meta_choice(const float *out, long long n_out, int actions, const double *limits) {
    int best = 0;
    if (n_out == actions) {
        for (int k = 1; k < actions; k++)
            if (out[k] > out[best]) best = k;
        return best;
    }
    best = -1;
    for (int k = 0; k < actions; k++)
        if (out[actions + k] <= limits[k] && (best < 0 || out[k] > out[best])) best = k;
    if (best >= 0) return best;
    best = 0;
    for (int k = 1; k < actions; k++)
        if (out[actions + k] < out[actions + best]) best = k;
    return best;
}

/* Head outputs for one observation buffer, or NULL with an exception set. */
static const float *outputs_of(Kernel *self, PyObject *observation, float *x) {
    Py_buffer view;
    if (PyObject_GetBuffer(observation, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
    Py_ssize_t n = view.len / (Py_ssize_t)sizeof(float);
    int not_float32 = view.itemsize != 4 || strcmp(view.format, "f") != 0;
    if (not_float32 || (self->half_bands == 0 ? n != self->dims[0] : (n % ROW != 0 || n < ROW || n > MAX_ROWS * ROW))) {
        PyBuffer_Release(&view);
        if (not_float32)
            PyErr_SetString(PyExc_ValueError, "the observation must be float32");
        else if (self->half_bands == 0)
            PyErr_Format(PyExc_ValueError, "the observation does not have this student's sensor shape: %zd values, "
                         "the student reads %lld", n, self->dims[0]);
        else
            PyErr_Format(PyExc_ValueError, "the observation does not have this student's sensor shape: %zd values "
                         "are not 1 to 65 rows of 5 (presence, x, y, vx, vy)", n);
        return NULL;
    }
    const float *in = (const float *)view.buf;
    if (self->tracked) {
        tracked_slots(self, in, n / ROW, x);
        in = x;
    } else if (self->half_bands > 0) {
        lane_slots(self, in, n / ROW, x);
        in = x;
    }
    const float *out = mlp(self, in);
    PyBuffer_Release(&view);
    return out;
}

/* The meta-action index for one observation, or -1 with an exception set. */
static int chosen(Kernel *self, PyObject *observation, const char *method) {
    if (self->actions == 0) {
        PyErr_Format(PyExc_TypeError, "%s() needs a meta-action student; use outputs()", method);
        return -1;
    }
    float x[MAX_SLOT_INPUTS];
    const float *out = outputs_of(self, observation, x);
    if (out == NULL) return -1;
    return meta_choice(out, self->dims[self->layers], self->actions, self->limits);
}

static PyObject *Kernel_choose(Kernel *self, PyObject *observation) {
    int k = chosen(self, observation, "choose");
    if (k < 0) return NULL;
    PyObject *choice = PyTuple_GET_ITEM(self->choices, k);
    Py_INCREF(choice);
    return choice;
}

static PyObject *Kernel_meta_action(Kernel *self, PyObject *observation) {
    int k = chosen(self, observation, "meta_action");
    return k < 0 ? NULL : PyLong_FromLong(k);
}

static PyObject *Kernel_outputs(Kernel *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "outputs(observation, out) takes two arguments");
        return NULL;
    }
    Py_buffer target;
    if (PyObject_GetBuffer(args[1], &target, PyBUF_C_CONTIGUOUS | PyBUF_WRITABLE | PyBUF_FORMAT) < 0) return NULL;
    long long n_out = self->dims[self->layers];
    if (target.itemsize != 4 || strcmp(target.format, "f") != 0 || target.len != n_out * (Py_ssize_t)sizeof(float)) {
        PyBuffer_Release(&target);
        PyErr_Format(PyExc_ValueError, "out must be a float32 array of %lld values", n_out);
        return NULL;
    }
    float x[MAX_SLOT_INPUTS];
    const float *out = outputs_of(self, args[0], x);
    if (out != NULL) memcpy(target.buf, out, n_out * sizeof(float));
    PyBuffer_Release(&target);
    if (out == NULL) return NULL;
    Py_RETURN_NONE;
}

static PyObject *Kernel_reset(Kernel *self, PyObject *Py_UNUSED(unused)) {
    memset(self->memory_rows, 0, sizeof self->memory_rows);
    Py_RETURN_NONE;
}

static PyObject *Kernel_reduce(Kernel *self, PyObject *Py_UNUSED(unused)) {
    /* A copy starts a fresh episode: the memory is not carried. */
    PyObject *flat = PyBytes_FromStringAndSize((const char *)self->flat, self->flat_len * (Py_ssize_t)sizeof(float));
    PyObject *dims = PyBytes_FromStringAndSize((const char *)self->dims, (self->layers + 1) * (Py_ssize_t)sizeof(long long));
    if (flat == NULL || dims == NULL) {
        Py_XDECREF(flat);
        Py_XDECREF(dims);
        return NULL;
    }
    PyObject *limits = PyBytes_FromStringAndSize((const char *)self->limits, self->actions * (Py_ssize_t)sizeof(double));
    if (limits == NULL) {
        Py_DECREF(flat);
        Py_DECREF(dims);
        return NULL;
    }
    return Py_BuildValue("O(NNiiiidOiiiiN)", Py_TYPE(self), flat, dims, self->half_bands, self->lateral, self->memory_frames,
                         self->actions, self->risk_limit, self->choices ? self->choices : Py_None, self->members,
                         self->aligned, self->tracked, self->risk_max, limits);
}

static int Kernel_init(Kernel *self, PyObject *args, PyObject *kwargs) {
    Py_buffer flat, dims, limits = {0};
    int half_bands, lateral, memory_frames, actions, members = 1, aligned = 0, tracked = 0, risk_max = 0;
    double risk_limit;
    PyObject *choices;
    if (!PyArg_ParseTuple(args, "y*y*ipiidO|ipppy*", &flat, &dims, &half_bands, &lateral, &memory_frames, &actions, &risk_limit,
                          &choices, &members, &aligned, &tracked, &risk_max, &limits))
        return -1;
    const char *problem = NULL;
    Py_ssize_t n_dims = dims.len / (Py_ssize_t)sizeof(long long);
    if (dims.len % sizeof(long long) != 0 || n_dims < 2 || n_dims > MAX_LAYERS + 1)
        problem = "dims must hold 2 to 17 int64 widths";
    else if (half_bands < 0 || half_bands > MAX_HALF_BANDS)
        problem = "half_bands must be 0 (the raw array) to 2 (lane slots two lanes to each side)";
    else if (memory_frames < 0 || memory_frames > MAX_MEMORY)
        problem = "memory must be 0 to 4 frames";
    else if (tracked && (half_bands == 0 || aligned))
        problem = "a tracked student reads lane slots, not aligned ones";
    else if (members < 1 || members > MAX_MEMBERS)
        problem = "members must be 1 to 8 networks";
    else if (members > 1 && (actions < 1 || actions > MAX_ACTIONS))
        problem = "an ensemble needs a meta-action student (1 to 16 actions)";
    else if (actions < 0 || (actions > 0 && (!PyTuple_Check(choices) || PyTuple_GET_SIZE(choices) != actions)))
        problem = "choices must be a tuple of one value per meta-action";
    else if (actions > MAX_ACTIONS)
        problem = "at most 16 meta-actions";
    else if (limits.obj != NULL && limits.len != actions * (Py_ssize_t)sizeof(double))
        problem = "limits must hold one float64 per meta-action";
    Py_ssize_t expected = 0;
    long long widest = 0, d[MAX_LAYERS + 1];
    const int slot_inputs = EGO_FEATURES + (PER_SLOT + (lateral != 0)) * 2 * (2 * half_bands + 1);
    if (problem == NULL) {
        memcpy(d, dims.buf, dims.len);
        for (Py_ssize_t l = 0; l < n_dims; l++) {
            if (d[l] < 1 || d[l] > 65536) problem = "every width must be between 1 and 65536";
            if (l > 0) {
                expected += d[l - 1] * d[l] + d[l];
                if (d[l] > widest) widest = d[l];
            }
        }
        if (problem == NULL && flat.len != members * expected * (Py_ssize_t)sizeof(float))
            problem = "flat does not hold the layers dims name, once per member";
        if (problem == NULL && half_bands > 0 && d[0] != slot_inputs)
            problem = "the input width is not the lane slots' width";
        if (problem == NULL && actions > 0 && d[n_dims - 1] != actions && d[n_dims - 1] != 2 * actions)
            problem = "a meta-action student outputs one or two values per action";
    }
    if (problem == NULL) {
        PyMem_Free(self->flat);
        PyMem_Free(self->scratch);
        PyMem_Free(self->combined);
        PyMem_Free(self->track_cost);
        self->track_cost = NULL;
        self->flat = PyMem_Malloc(flat.len);
        self->scratch = PyMem_Malloc(2 * widest * sizeof(float));
        self->combined = PyMem_Malloc(d[n_dims - 1] * sizeof(float));
        if (tracked) self->track_cost = PyMem_Malloc((size_t)MAX_TRACKS * (MAX_ROWS - 1) * sizeof(double));
        if (self->flat == NULL || self->scratch == NULL || self->combined == NULL || (tracked && self->track_cost == NULL)) {
            PyBuffer_Release(&flat);
            PyBuffer_Release(&dims);
            if (limits.obj != NULL) PyBuffer_Release(&limits);
            PyErr_NoMemory();
            return -1;
        }
        memcpy(self->flat, flat.buf, flat.len);
        self->flat_len = members * expected;
        self->members = members;
        memcpy(self->dims, d, n_dims * sizeof(long long));
        self->layers = (int)n_dims - 1;
        self->widest = widest;
        self->half_bands = half_bands;
        self->lateral = lateral != 0;
        self->memory_frames = half_bands > 0 ? memory_frames : 0;
        self->aligned = aligned != 0;
        self->tracked = tracked != 0;
        self->risk_max = risk_max != 0;
        self->slot_inputs = slot_inputs;
        self->actions = actions;
        self->risk_limit = risk_limit;
        for (int k = 0; k < MAX_ACTIONS; k++) self->limits[k] = risk_limit;
        if (limits.obj != NULL) memcpy(self->limits, limits.buf, limits.len);
        Py_XSETREF(self->choices, actions > 0 ? Py_NewRef(choices) : NULL);
        memset(self->memory_rows, 0, sizeof self->memory_rows);
    }
    PyBuffer_Release(&flat);
    PyBuffer_Release(&dims);
    if (limits.obj != NULL) PyBuffer_Release(&limits);
    if (problem != NULL) {
        PyErr_SetString(PyExc_ValueError, problem);
        return -1;
    }
    return 0;
}

static void Kernel_dealloc(Kernel *self) {
    PyMem_Free(self->flat);
    PyMem_Free(self->combined);
    PyMem_Free(self->scratch);
    PyMem_Free(self->track_cost);
    Py_XDECREF(self->choices);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyMethodDef Kernel_methods[] = {
    {"choose", (PyCFunction)Kernel_choose, METH_O, "choices[the meta-action index] for one observation"},
    {"meta_action", (PyCFunction)Kernel_meta_action, METH_O, "the meta-action index for one observation"},
    {"outputs", (PyCFunction)(void (*)(void))Kernel_outputs, METH_FASTCALL, "outputs(observation, out): out <- the head outputs"},
    {"reset", (PyCFunction)Kernel_reset, METH_NOARGS, "forget the remembered frames (an episode starts)"},
    {"__reduce__", (PyCFunction)Kernel_reduce, METH_NOARGS, NULL},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "drive_il.learning._kernels.Kernel",
    .tp_doc = "Kernel(flat, dims, half_bands, lateral, memory, actions, risk_limit, choices, members=1, aligned=False, tracked=False, risk_max=False, limits=b''): a student's decision",
    .tp_basicsize = sizeof(Kernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Kernel_init,
    .tp_dealloc = (destructor)Kernel_dealloc,
    .tp_methods = Kernel_methods,
};

static struct PyModuleDef kernels_module = {
    PyModuleDef_HEAD_INIT, "_kernels", "A driving student's decision as one C call.", -1, NULL,
};

PyMODINIT_FUNC PyInit__kernels(void) {
    if (PyType_Ready(&KernelType) < 0) return NULL;
    PyObject *module = PyModule_Create(&kernels_module);
    if (module == NULL) return NULL;
    if (PyModule_AddObjectRef(module, "Kernel", (PyObject *)&KernelType) < 0) {
        Py_DECREF(module);
        return NULL;
    }
    if (PyModule_AddIntConstant(module, "MAX_HALF_BANDS", MAX_HALF_BANDS) < 0 ||
        PyModule_AddIntConstant(module, "MAX_MEMORY", MAX_MEMORY) < 0) {
        Py_DECREF(module);
        return NULL;
    }
    return module;
}
