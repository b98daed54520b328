/* What the FMI layers share (slave_core.c): the behaviour of the native FMUs that does not
 * depend on the FMI version, called by fmi2_slave.c and fmi3_slave.c with the host's arguments.
 *
 * Every function that can fail logs the reason with slave_error (the message names the variable,
 * value or call) and returns STATUS_ERROR, -1 or NULL; the instance stays usable. The layers
 * translate SlaveStatus to their own status type (same numbers) and check the call sequence. */
#ifndef OMNIMAV_SLAVE_CORE_H
#define OMNIMAV_SLAVE_CORE_H

#include <stddef.h>

#include "slave.h"

/* Start an FMI call on an instance (NULL stays NULL): forget the statuses logged before. */
INTERNAL Slave *slave_begin(void *instance);
/* End an FMI call with the worse of ``status`` and what was logged during it. */
INTERNAL SlaveStatus slave_finish(const Slave *s, SlaveStatus status);

/* Fill a zeroed Slave (inside the layer's instance) for ``layer``: copy the name, allocate the
 * model data, set the start values. 0, or -1 after logging (out of memory; nothing to free). */
INTERNAL int slave_create(Slave *s, const SlaveLayer *layer, const char *instance_name, int logging_on);
/* Free what slave_create allocated and the instance itself (the layer's malloc'ed struct that
 * starts with s); nothing for NULL. */
INTERNAL void slave_destroy(Slave *s);
/* Back to the state right after slave_create: start values, time 0, model data zeroed. */
INTERNAL void slave_restart(Slave *s);

/* The experiment's start and stop time (fmi2SetupExperiment, fmi3EnterInitializationMode;
 * ``stop_defined`` false: no stop time); STATUS_ERROR, changing nothing, unless the start time is
 * finite and the stop time not before it (nor NaN). doStep then refuses a step that ends after it. */
INTERNAL SlaveStatus slave_setup_experiment(Slave *s, double start_time, int stop_defined, double stop_time);

/* Start the FMI call ``function`` if it is allowed in the current life-cycle state (``modes``:
 * a set of 1 << mode, of which only the states of the instance's interface count; ``names``: the
 * layer's SLAVE_MODES state names); else log "<function> is not allowed in state <state> (only in
 * <states>)", or "<function> is a co-simulation function; this instance was instantiated for
 * Model Exchange" when no state of the interface allows it, and return -1. */
INTERNAL int slave_allowed(Slave *s, const char *function, unsigned modes, const char *const names[SLAVE_MODES]);
/* exitInitializationMode: build the model from the parameters; initialised on success. */
INTERNAL SlaveStatus slave_initialize(Slave *s);

/* Check vr[] for reading as ``type`` and make the outputs among them current in core.values
 * (VR_TIME, where the layer has it, reads core.time). */
INTERNAL SlaveStatus slave_prepare_get(Slave *s, const ValueReference vr[], size_t nvr, int type);
/* Set one variable accessed as ``type`` (checks: reference, type, causality, parameters fixed
 * after initialisation, finite Reals); a refused value is logged and the previous one kept. */
INTERNAL void slave_set(Slave *s, ValueReference vr, int type, double value);
/* String access: the FMUs have no String variables (STATUS_ERROR unless nvr is 0). */
INTERNAL SlaveStatus slave_no_strings(Slave *s, size_t nvr);

/* doStep(t, h): check the arguments (initialised, h finite and > 0, t finite, t the FMU's time
 * and t + h not after the stop time, both within SLAVE_TIME_TOLERANCE), run model_step; on
 * success the time is t + h. */
INTERNAL SlaveStatus slave_step(Slave *s, double t, double h);

/* A call of an optional capability the FMU does not have: STATUS_ERROR, naming the function and
 * the modelDescription.xml attribute that says so. */
INTERNAL SlaveStatus slave_unsupported(Slave *s, const char *function, const char *capability);

/* FMU state: SlaveCore and the model data in one block (reused when ``reuse`` is not NULL).
 * ``function`` names the FMI call in messages. */
INTERNAL void *slave_get_state(Slave *s, void *reuse);
INTERNAL SlaveStatus slave_set_state(Slave *s, const void *state, const char *function);
/* Free a state (NULL: nothing) and set the host's pointer to NULL. */
INTERNAL void slave_free_state(void **state);
/* Serialised: a header (GUID, sizes) then the block, slave_serialized_size() bytes. */
INTERNAL size_t slave_serialized_size(void);
INTERNAL SlaveStatus slave_serialize(Slave *s, const void *state, unsigned char *buffer, size_t size,
                                     const char *function);
INTERNAL void *slave_deserialize(Slave *s, const unsigned char *buffer, size_t size);

#endif
