/* The FMI-version-independent part of the native FMUs' generic layers (see slave_core.h).
 *
 * Behaves like the PythonFMU slaves' TableSlave (fmu_src/pythonfmu/runtime.py) behind the status shim:
 * every failure is an error with a logged message naming the variable and value; the instance
 * stays usable (a later call may succeed); FMU state is a copy of the values, the time and the
 * model's data. */
#include "slave_core.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common.h"

/* A logged message: at most LOG_SIZE bytes; the instance name in its prefix is cut after
 * NAME_LIMIT characters (marked "..."), so that the text of the message is never lost.
 * NAME_LIMIT and SLAVE_TIME_TOLERANCE (two communication points are the same time when they
 * differ by at most this, relative to max(1 s, |time|)) are runtime.py's, in model_table.h. */
#define LOG_SIZE 2048

/* Serialized FMU state: this header, then SlaveCore, then the model data. */
typedef struct {
    char guid[64];
    size_t core_size, model_size;
} StateHeader;

typedef struct {
    SlaveCore core;
    unsigned char model[]; /* model_data_size() bytes */
} SavedState;

void slave_log(Slave *s, SlaveStatus status, const char *format, ...)
{
    if (status > s->call_status) s->call_status = status;
    if (status == STATUS_OK && !s->logging_on) return;
    char text[LOG_SIZE], escaped[LOG_SIZE];
    int cut = strlen(s->instance_name) > NAME_LIMIT;
    int n = snprintf(text, sizeof text, "%s '%.*s%s': ", MODEL_NAME, NAME_LIMIT, s->instance_name, cut ? "..." : "");
    if (n < 0 || (size_t)n >= sizeof text) n = 0; /* cannot happen: MODEL_NAME and NAME_LIMIT are short */
    va_list args;
    va_start(args, format);
    vsnprintf(text + n, sizeof text - (size_t)n, format, args);
    va_end(args);
    /* an FMI 2.0 logger takes the message as a printf format: like the PythonFMU slaves, write
     * no literal % (the same in FMI 3.0, so that both layers' messages are the same) */
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 9 < sizeof escaped; ++i) {
        if (text[i] == '%') {
            memcpy(escaped + j, " percent", 8);
            j += 8;
        } else {
            escaped[j++] = text[i];
        }
    }
    escaped[j] = '\0';
    const char *category = status == STATUS_OK ? "logAll" : status == STATUS_WARNING ? "logStatusWarning" : "logStatusError";
    s->layer->emit(s, status, category, escaped);
}

Slave *slave_begin(void *instance)
{
    Slave *s = (Slave *)instance;
    if (s != NULL) s->call_status = STATUS_OK;
    return s;
}

SlaveStatus slave_finish(const Slave *s, SlaveStatus status)
{
    return status > s->call_status ? status : s->call_status;
}

int slave_allowed(Slave *s, const char *function, unsigned modes, const char *const names[SLAVE_MODES])
{
    modes &= s->model_exchange ? ~(1u << SLAVE_STEP_MODE) : ~SLAVE_MODEL_EXCHANGE_MODES; /* the interface's */
    if (modes & (1u << s->core.mode)) return 0;
    if (modes == 0) {
        slave_error(s, "%s is a %s function; this instance was instantiated for %s", function,
                    s->model_exchange ? "co-simulation" : "Model Exchange",
                    s->model_exchange ? "Model Exchange" : "co-simulation");
        return -1;
    }
    char allowed[128] = "";
    for (int mode = 0; mode < SLAVE_MODES; ++mode) {
        if (!(modes & (1u << mode))) continue;
        if (allowed[0]) strncat(allowed, ", ", sizeof allowed - strlen(allowed) - 1);
        strncat(allowed, names[mode], sizeof allowed - strlen(allowed) - 1);
    }
    slave_error(s, "%s is not allowed in state %s (only in %s)", function, names[s->core.mode], allowed);
    return -1;
}

/* ------------------------------------------------------------------------ life cycle */
void slave_restart(Slave *s)
{
    memset(&s->core, 0, sizeof s->core);
    for (int vr = 0; vr < N_VARS; ++vr) s->core.values[vr] = VAR_START[vr];
    s->core.stop_time = INFINITY;
    s->core.dirty = 1;
    memset(s->model, 0, model_data_size());
}

int slave_create(Slave *s, const SlaveLayer *layer, const char *instance_name, int logging_on)
{
    size_t length = strlen(instance_name) + 1;
    char *name = malloc(length);
    void *model = calloc(1, model_data_size() ? model_data_size() : 1);
    s->layer = layer;
    s->logging_on = logging_on;
    if (name == NULL || model == NULL) {
        free(name); free(model);
        s->instance_name = (char *)instance_name;
        slave_error(s, "out of memory");
        s->instance_name = NULL;
        return -1;
    }
    memcpy(name, instance_name, length);
    s->instance_name = name;
    s->model = model;
    slave_restart(s);
    return 0;
}

void slave_destroy(Slave *s)
{
    if (s == NULL) return;
    free(s->model);
    free(s->instance_name);
    free(s);
}

SlaveStatus slave_setup_experiment(Slave *s, double start_time, int stop_defined, double stop_time)
{
    char stop[32], start[32];
    if (!isfinite(start_time)) {
        format_repr(start_time, start, sizeof start);
        slave_error(s, "start time %s must be finite", start);
        return STATUS_ERROR;
    }
    if (stop_defined && !(stop_time >= start_time)) {
        format_repr(stop_time, stop, sizeof stop);
        format_repr(start_time, start, sizeof start);
        slave_error(s, "stop time %s is before the start time %s", stop, start);
        return STATUS_ERROR;
    }
    s->core.time = start_time;
    s->core.stop_time = stop_defined ? stop_time : INFINITY;
    return STATUS_OK;
}

SlaveStatus slave_initialize(Slave *s)
{
    s->core.dirty = 1;
    if (model_initialize(s) != 0) return STATUS_ERROR;
    s->core.initialized = 1;
    return STATUS_OK;
}

/* ------------------------------------------------------------------------ values */
/* Check a value reference for access as ``type``; log and return -1 if it is not one. */
static int check_reference(Slave *s, ValueReference vr, int type)
{
    if (vr >= N_VARS + (s->layer->has_time ? 1 : 0)) {
        slave_error(s, "no variable has value reference %u", vr);
        return -1;
    }
    int found = vr == VR_TIME ? TYPE_REAL : VAR_TYPE[vr];
    if (found != type) {
        const char *const *names = s->layer->type_names;
        slave_error(s, "%s (value reference %u) is %s, not %s", vr == VR_TIME ? "time" : VAR_NAME[vr], vr, names[found],
                    names[type]);
        return -1;
    }
    return 0;
}

SlaveStatus slave_prepare_get(Slave *s, const ValueReference vr[], size_t nvr, int type)
{
    int outputs = 0;
    for (size_t i = 0; i < nvr; ++i) {
        if (check_reference(s, vr[i], type)) return STATUS_ERROR;
        /* outputs or locals (state derivatives): computed by the model */
        outputs |= vr[i] != VR_TIME && (VAR_CAUSALITY[vr[i]] == CAUSALITY_OUTPUT || VAR_CAUSALITY[vr[i]] == CAUSALITY_LOCAL);
    }
    if (outputs && model_outputs(s, vr, nvr) != 0) return STATUS_ERROR;
    for (size_t i = 0; type == TYPE_REAL && outputs && i < nvr; ++i) { /* no non-finite output with OK */
        double value = vr[i] == VR_TIME ? s->core.time : s->core.values[vr[i]];
        if (vr[i] == VR_TIME || VAR_CAUSALITY[vr[i]] != CAUSALITY_OUTPUT || isfinite(value)) continue;
        char text[32], t[32];
        format_repr(value, text, sizeof text);
        format_repr(s->core.time, t, sizeof t);
        slave_error(s, "cannot compute output %s: it is %s at t = %s s (the inputs or parameters now set are too "
                    "large for the model: its arithmetic overflows)", VAR_NAME[vr[i]], text, t);
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

void slave_set(Slave *s, ValueReference vr, int type, double value)
{
    if (check_reference(s, vr, type)) return;
    if (vr == VR_TIME) {
        slave_error(s, "time is the independent variable and cannot be set");
        return;
    }
    const char *name = VAR_NAME[vr];
    int causality = VAR_CAUSALITY[vr];
    if (causality == CAUSALITY_INPUT && VAR_TYPE[vr] == TYPE_REAL && isfinite(value)) { /* the hot path */
        s->core.values[vr] = value;
        s->core.dirty = 1;
        return;
    }
    char text[32], kept[32];
    format_repr(value, text, sizeof text);
    if (causality == CAUSALITY_OUTPUT || causality == CAUSALITY_LOCAL) {
        slave_error(s, "%s is %s and cannot be set", name,
                    causality == CAUSALITY_OUTPUT ? "an output" : "a state derivative (local)");
        return;
    }
    if (causality == CAUSALITY_PARAMETER && s->core.initialized) {
        slave_error(s, "parameter %s is fixed: set it before initialisation (ignored %s)", name, text);
        return;
    }
    if (VAR_TYPE[vr] == TYPE_REAL && !isfinite(value)) {
        format_repr(s->core.values[vr], kept, sizeof kept);
        slave_error(s, "%s %s = %s is not finite; keeping %s", causality == CAUSALITY_INPUT ? "input" : "parameter",
                    name, text, kept);
        return;
    }
    s->core.values[vr] = value;
    s->core.dirty = 1;
}

SlaveStatus slave_no_strings(Slave *s, size_t nvr)
{
    if (nvr == 0) return STATUS_OK;
    slave_error(s, "this FMU has no String variables");
    return STATUS_ERROR;
}

/* ------------------------------------------------------------------------ stepping */
SlaveStatus slave_step(Slave *s, double t, double h)
{
    char text[32];
    if (!s->core.initialized) {
        slave_error(s, "doStep before a successful initialisation");
        return STATUS_ERROR;
    }
    if (!(isfinite(h) && h > 0.0)) {
        format_repr(h, text, sizeof text);
        slave_error(s, "communication step size %s must be finite and > 0", text);
        return STATUS_ERROR;
    }
    if (!isfinite(t)) {
        format_repr(t, text, sizeof text);
        slave_error(s, "communication point %s must be finite", text);
        return STATUS_ERROR;
    }
    char other[32];
    if (fabs(t - s->core.time) > SLAVE_TIME_TOLERANCE * fmax(1.0, fabs(s->core.time))) {
        format_repr(t, text, sizeof text);
        format_repr(s->core.time, other, sizeof other);
        slave_error(s, "doStep: communication point %s is not this FMU's current time %s (steps must follow each "
                    "other; roll back with the FMU state)", text, other);
        return STATUS_ERROR;
    }
    if (t + h > s->core.stop_time + SLAVE_TIME_TOLERANCE * fmax(1.0, fabs(s->core.stop_time))) {
        format_repr(t + h, text, sizeof text);
        format_repr(s->core.stop_time, other, sizeof other);
        slave_error(s, "doStep: the step ends at %s, after the stop time %s", text, other);
        return STATUS_ERROR;
    }
    if (model_step(s, t, h) != 0) return STATUS_ERROR;
    s->core.time = t + h;
    s->core.dirty = 1;
    return STATUS_OK;
}

SlaveStatus slave_unsupported(Slave *s, const char *function, const char *capability)
{
    slave_error(s, "%s is not supported (modelDescription.xml: %s)", function, capability);
    return STATUS_ERROR;
}

/* ------------------------------------------------------------------------ FMU state */
static size_t saved_size(void) { return sizeof(SavedState) + model_data_size(); }

/* Check that ``core`` holds values this FMU could have reached: a life-cycle state, finite times,
 * every parameter and input finite and every Integer and Boolean whole (a damaged block is refused,
 * the instance left as it was); -1 after logging. */
static int check_saved(Slave *s, const char *function, const SlaveCore *core)
{
    if (core->mode < 0 || core->mode >= SLAVE_MODES || !isfinite(core->time) || isnan(core->stop_time)) {
        slave_error(s, "%s: the FMU state is damaged (state %d, time or stop time not a number)", function, core->mode);
        return -1;
    }
    for (int vr = 0; vr < N_VARS; ++vr) {
        double v = core->values[vr];
        if ((VAR_CAUSALITY[vr] != CAUSALITY_OUTPUT && !isfinite(v)) || (VAR_TYPE[vr] != TYPE_REAL && v != floor(v))) {
            char text[32];
            format_repr(v, text, sizeof text);
            slave_error(s, "%s: the FMU state is damaged (%s = %s)", function, VAR_NAME[vr], text);
            return -1;
        }
    }
    return 0;
}

void *slave_get_state(Slave *s, void *reuse)
{
    SavedState *saved = reuse != NULL ? (SavedState *)reuse : malloc(saved_size());
    if (saved == NULL) {
        slave_error(s, "out of memory for the FMU state");
        return NULL;
    }
    saved->core = s->core;
    memcpy(saved->model, s->model, model_data_size());
    return saved;
}

SlaveStatus slave_set_state(Slave *s, const void *state, const char *function)
{
    if (state == NULL) {
        slave_error(s, "%s: no state given", function);
        return STATUS_ERROR;
    }
    const SavedState *saved = (const SavedState *)state;
    if (check_saved(s, function, &saved->core)) return STATUS_ERROR;
    s->core = saved->core;
    memcpy(s->model, saved->model, model_data_size());
    return STATUS_OK;
}

void slave_free_state(void **state)
{
    if (state == NULL) return;
    free(*state);
    *state = NULL;
}

static StateHeader state_header(void)
{
    StateHeader header;
    memset(&header, 0, sizeof header);
    snprintf(header.guid, sizeof header.guid, "%s", MODEL_GUID);
    header.core_size = sizeof(SlaveCore);
    header.model_size = model_data_size();
    return header;
}

size_t slave_serialized_size(void) { return sizeof(StateHeader) + saved_size(); }

SlaveStatus slave_serialize(Slave *s, const void *state, unsigned char *buffer, size_t size, const char *function)
{
    if (state == NULL || size < slave_serialized_size()) {
        slave_error(s, "%s: no state or a buffer of %zu bytes (needs %zu)", function, size, slave_serialized_size());
        return STATUS_ERROR;
    }
    StateHeader header = state_header();
    memcpy(buffer, &header, sizeof header);
    memcpy(buffer + sizeof header, state, saved_size());
    return STATUS_OK;
}

void *slave_deserialize(Slave *s, const unsigned char *buffer, size_t size)
{
    StateHeader expected = state_header(), found;
    if (size != slave_serialized_size()) {
        slave_error(s, "serialized FMU state has %zu bytes, this FMU's have %zu", size, slave_serialized_size());
        return NULL;
    }
    memcpy(&found, buffer, sizeof found);
    if (memcmp(&found, &expected, sizeof found) != 0) {
        slave_error(s, "serialized FMU state is from another FMU (GUID %.63s, this FMU's is %s)", found.guid, MODEL_GUID);
        return NULL;
    }
    SavedState *saved = malloc(saved_size());
    if (saved == NULL) {
        slave_error(s, "out of memory for the FMU state");
        return NULL;
    }
    memcpy(saved, buffer + sizeof found, saved_size());
    if (check_saved(s, "deserialize", &saved->core)) {
        free(saved);
        return NULL;
    }
    return saved;
}
