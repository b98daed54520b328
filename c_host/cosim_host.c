/* cosim_host: the project's own plain-C co-simulation host for the native FMI 2.0 FMUs.
 *
 *   cosim_host run PLAN STEP STOP OUT BINARY...
 *       Run the system described by PLAN (written by c_host/plan.py from the master's own
 *       exchange plan: components, start values, exchange stages, recorded columns) with the
 *       fixed communication step STEP up to STOP, loading component i from BINARY i (a .so,
 *       .dll or .dylib, in the plan's component order), and write every recorded output at
 *       every communication point to the CSV file OUT ("time" then one column per output,
 *       %.17g, as harness.cosim.results.Result.to_csv writes it); OUT "-" writes nothing (a
 *       benchmark's floor: the stepping and the exchanges alone).
 *   cosim_host badcalls BINARY GUID RESOURCES REAL_INPUT_VR
 *       Make bad calls on one FMU and print, one line per call, "call<TAB>status<TAB>message"
 *       (the status the call returned and the last message the FMU logged during it).
 *
 * The run is fixed-step Gauss-Seidel exactly as harness/cosim/master.py runs it: fmi2SetupExperiment
 * and the start values (one fmi2Set* call per value) for each component, every
 * fmi2EnterInitializationMode, one exchange, every fmi2ExitInitializationMode; then at each
 * communication point t_k = start + k h (the last one is STOP): the exchange, the record, and
 * fmi2DoStep(t_k, t_{k+1} - t_k) of every component in the plan's order. An exchange runs the
 * stages in order; a stage first reads its outputs (one fmi2Get* call per component and type)
 * into the row of recorded values, then sets its inputs from that row (one fmi2Set* call per
 * component and type). The unconnected outputs are read after the exchange, before recording.
 * Any status above Warning ends the run with a message and exit code 1.
 *
 * Plain C99 with dlopen (POSIX) or LoadLibrary (Windows); the FMI 2.0 headers come from FMPy. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
static Library library_open(const char *path) { return LoadLibraryA(path); }
static void *library_symbol(Library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static void library_close(Library lib) { FreeLibrary(lib); }
#else
#include <dlfcn.h>
typedef void *Library;
static Library library_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *library_symbol(Library lib, const char *name) { return dlsym(lib, name); }
static void library_close(Library lib) { dlclose(lib); }
#endif

#define MAX_TEXT 4096

/* ------------------------------------------------------------------ one loaded FMU */
typedef struct {
    Library library;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization;
    fmi2ExitInitializationModeTYPE *exit_initialization;
    fmi2TerminateTYPE *terminate;
    fmi2GetRealTYPE *get_real;
    fmi2GetIntegerTYPE *get_integer;
    fmi2GetBooleanTYPE *get_boolean;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2DoStepTYPE *do_step;
    fmi2Component instance;
    char name[256];
    char last_message[MAX_TEXT]; /* the last message logged with status Warning or worse */
} Fmu;

static void fail(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    fputs("cosim_host: ", stderr);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    exit(1);
}

/* The FMI 2.0 logger: the componentEnvironment is the Fmu. */
static void logger(fmi2ComponentEnvironment env, fmi2String instance_name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    char text[MAX_TEXT];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message ? message : "", args);
    va_end(args);
    Fmu *fmu = (Fmu *)env;
    if (fmu != NULL && status >= fmi2Warning) memcpy(fmu->last_message, text, sizeof text);
    (void)instance_name; (void)category;
}

static void *symbol(Fmu *fmu, const char *path, const char *name)
{
    void *f = library_symbol(fmu->library, name);
    if (f == NULL) fail("%s does not export %s", path, name);
    return f;
}

static void load(Fmu *fmu, const char *path)
{
    memset(fmu, 0, sizeof *fmu);
    fmu->library = library_open(path);
    if (fmu->library == NULL) fail("cannot load %s", path);
    fmu->instantiate = (fmi2InstantiateTYPE *)symbol(fmu, path, "fmi2Instantiate");
    fmu->free_instance = (fmi2FreeInstanceTYPE *)symbol(fmu, path, "fmi2FreeInstance");
    fmu->setup_experiment = (fmi2SetupExperimentTYPE *)symbol(fmu, path, "fmi2SetupExperiment");
    fmu->enter_initialization = (fmi2EnterInitializationModeTYPE *)symbol(fmu, path, "fmi2EnterInitializationMode");
    fmu->exit_initialization = (fmi2ExitInitializationModeTYPE *)symbol(fmu, path, "fmi2ExitInitializationMode");
    fmu->terminate = (fmi2TerminateTYPE *)symbol(fmu, path, "fmi2Terminate");
    fmu->get_real = (fmi2GetRealTYPE *)symbol(fmu, path, "fmi2GetReal");
    fmu->get_integer = (fmi2GetIntegerTYPE *)symbol(fmu, path, "fmi2GetInteger");
    fmu->get_boolean = (fmi2GetBooleanTYPE *)symbol(fmu, path, "fmi2GetBoolean");
    fmu->set_real = (fmi2SetRealTYPE *)symbol(fmu, path, "fmi2SetReal");
    fmu->set_integer = (fmi2SetIntegerTYPE *)symbol(fmu, path, "fmi2SetInteger");
    fmu->set_boolean = (fmi2SetBooleanTYPE *)symbol(fmu, path, "fmi2SetBoolean");
    fmu->do_step = (fmi2DoStepTYPE *)symbol(fmu, path, "fmi2DoStep");
}

static fmi2CallbackFunctions callbacks_for(Fmu *fmu)
{
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, fmu};
    return callbacks;
}

static const char *status_label(fmi2Status status)
{
    static const char *const labels[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};
    return (unsigned)status < 6 ? labels[status] : "?";
}

/* End the run on a status above Warning, naming the FMU, the call and its message. */
static void check(Fmu *fmu, const char *call, double t, fmi2Status status)
{
    if (status > fmi2Warning)
        fail("FMU '%s' returned %s from %s at t = %g s: %s", fmu->name, status_label(status), call, t,
             fmu->last_message);
}

/* ------------------------------------------------------------------ the plan */
/* A batch of variables of one component and type: one fmi2Get* or fmi2Set* call. Column[i] is
 * the row position read into (a read) or taken from (a write) for vr[i]. */
typedef struct {
    int component;
    char type; /* 'R', 'I' or 'B' */
    int n;
    fmi2ValueReference *vr;
    int *column;
    fmi2Real *reals;
    fmi2Integer *integers;
    fmi2Boolean *booleans;
} Batch;

typedef struct {
    int n_reads, n_writes;
    Batch *reads, *writes;
} Stage;

typedef struct {
    int component;
    char type;
    fmi2ValueReference vr;
    double value;
} StartValue;

typedef struct {
    int n_components;
    char (*names)[256];
    char (*guids)[64];
    int n_columns;
    char (*columns)[256];
    int n_starts;
    StartValue *starts;
    int n_stages;
    Stage *stages;
    Batch extra; /* unconnected outputs, grouped like a stage's reads */
    int n_extra;
    Batch *extras;
} Plan;

static void expect(FILE *f, const char *word, const char *path)
{
    char token[64];
    if (fscanf(f, "%63s", token) != 1 || strcmp(token, word) != 0)
        fail("%s: expected '%s', got '%s'", path, word, token);
}

static int read_int(FILE *f, const char *path)
{
    int value;
    if (fscanf(f, "%d", &value) != 1 || value < 0) fail("%s: expected a count or an index", path);
    return value;
}

static void *allocate(size_t count, size_t size)
{
    void *p = calloc(count ? count : 1, size);
    if (p == NULL) fail("out of memory");
    return p;
}

static void read_batch(FILE *f, const char *path, const Plan *plan, Batch *batch, int with_vr)
{
    char type[8];
    batch->component = read_int(f, path);
    if (batch->component >= plan->n_components || fscanf(f, "%7s", type) != 1 || strchr("RIB", type[0]) == NULL)
        fail("%s: bad batch (component %d)", path, batch->component);
    batch->type = type[0];
    batch->n = read_int(f, path);
    batch->vr = allocate((size_t)batch->n, sizeof *batch->vr);
    batch->column = allocate((size_t)batch->n, sizeof *batch->column);
    batch->reals = allocate((size_t)batch->n, sizeof *batch->reals);
    batch->integers = allocate((size_t)batch->n, sizeof *batch->integers);
    batch->booleans = allocate((size_t)batch->n, sizeof *batch->booleans);
    for (int i = 0; i < batch->n; ++i) {
        unsigned vr;
        if (with_vr) {
            if (fscanf(f, "%u", &vr) != 1) fail("%s: expected a value reference", path);
            batch->vr[i] = vr;
        }
        batch->column[i] = read_int(f, path);
        if (batch->column[i] >= plan->n_columns) fail("%s: column %d out of range", path, batch->column[i]);
    }
}

/* A read batch's value references are those of its columns (given in the column table). */
static void column_vrs(Batch *batch, const fmi2ValueReference *column_vr)
{
    for (int i = 0; i < batch->n; ++i) batch->vr[i] = column_vr[batch->column[i]];
}

static void read_plan(const char *path, Plan *plan)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) fail("cannot open the plan %s", path);
    expect(f, "omnimav-cosim-plan", path);
    expect(f, "1", path);
    expect(f, "components", path);
    plan->n_components = read_int(f, path);
    plan->names = allocate((size_t)plan->n_components, sizeof *plan->names);
    plan->guids = allocate((size_t)plan->n_components, sizeof *plan->guids);
    for (int i = 0; i < plan->n_components; ++i)
        if (fscanf(f, "%255s %63s", plan->names[i], plan->guids[i]) != 2) fail("%s: bad component %d", path, i);
    expect(f, "columns", path);
    plan->n_columns = read_int(f, path);
    plan->columns = allocate((size_t)plan->n_columns, sizeof *plan->columns);
    fmi2ValueReference *column_vr = allocate((size_t)plan->n_columns, sizeof *column_vr);
    for (int i = 0; i < plan->n_columns; ++i) {
        unsigned vr;
        if (fscanf(f, "%255s %u", plan->columns[i], &vr) != 2) fail("%s: bad column %d", path, i);
        column_vr[i] = vr;
    }
    expect(f, "starts", path);
    plan->n_starts = read_int(f, path);
    plan->starts = allocate((size_t)plan->n_starts, sizeof *plan->starts);
    for (int i = 0; i < plan->n_starts; ++i) {
        StartValue *s = &plan->starts[i];
        char type[8];
        unsigned vr;
        if (fscanf(f, "%d %7s %u %lf", &s->component, type, &vr, &s->value) != 4 || s->component < 0 ||
            s->component >= plan->n_components || strchr("RIB", type[0]) == NULL)
            fail("%s: bad start value %d", path, i);
        s->type = type[0];
        s->vr = vr;
    }
    expect(f, "stages", path);
    plan->n_stages = read_int(f, path);
    plan->stages = allocate((size_t)plan->n_stages, sizeof *plan->stages);
    for (int k = 0; k < plan->n_stages; ++k) {
        Stage *stage = &plan->stages[k];
        expect(f, "stage", path);
        stage->n_reads = read_int(f, path);
        stage->reads = allocate((size_t)stage->n_reads, sizeof *stage->reads);
        for (int i = 0; i < stage->n_reads; ++i) {
            read_batch(f, path, plan, &stage->reads[i], 0);
            column_vrs(&stage->reads[i], column_vr);
        }
        stage->n_writes = read_int(f, path);
        stage->writes = allocate((size_t)stage->n_writes, sizeof *stage->writes);
        for (int i = 0; i < stage->n_writes; ++i) read_batch(f, path, plan, &stage->writes[i], 1);
    }
    expect(f, "unconnected", path);
    plan->n_extra = read_int(f, path);
    plan->extras = allocate((size_t)plan->n_extra, sizeof *plan->extras);
    for (int i = 0; i < plan->n_extra; ++i) {
        read_batch(f, path, plan, &plan->extras[i], 0);
        column_vrs(&plan->extras[i], column_vr);
    }
    expect(f, "end", path);
    free(column_vr);
    fclose(f);
}

/* ------------------------------------------------------------------ the exchange */
static void get_batch(Fmu *fmus, const Batch *b, double *row, double t)
{
    Fmu *fmu = &fmus[b->component];
    size_t n = (size_t)b->n;
    if (b->type == 'R') {
        check(fmu, "fmi2GetReal", t, fmu->get_real(fmu->instance, b->vr, n, b->reals));
        for (size_t i = 0; i < n; ++i) row[b->column[i]] = b->reals[i];
    } else if (b->type == 'I') {
        check(fmu, "fmi2GetInteger", t, fmu->get_integer(fmu->instance, b->vr, n, b->integers));
        for (size_t i = 0; i < n; ++i) row[b->column[i]] = (double)b->integers[i];
    } else {
        check(fmu, "fmi2GetBoolean", t, fmu->get_boolean(fmu->instance, b->vr, n, b->booleans));
        for (size_t i = 0; i < n; ++i) row[b->column[i]] = (double)b->booleans[i];
    }
}

static void set_batch(Fmu *fmus, const Batch *b, const double *row, double t)
{
    Fmu *fmu = &fmus[b->component];
    size_t n = (size_t)b->n;
    if (b->type == 'R') {
        for (size_t i = 0; i < n; ++i) b->reals[i] = row[b->column[i]];
        check(fmu, "fmi2SetReal", t, fmu->set_real(fmu->instance, b->vr, n, b->reals));
    } else if (b->type == 'I') {
        for (size_t i = 0; i < n; ++i) b->integers[i] = (fmi2Integer)row[b->column[i]];
        check(fmu, "fmi2SetInteger", t, fmu->set_integer(fmu->instance, b->vr, n, b->integers));
    } else {
        for (size_t i = 0; i < n; ++i) b->booleans[i] = row[b->column[i]] != 0.0;
        check(fmu, "fmi2SetBoolean", t, fmu->set_boolean(fmu->instance, b->vr, n, b->booleans));
    }
}

static void exchange(Fmu *fmus, const Plan *plan, double *row, double t)
{
    for (int k = 0; k < plan->n_stages; ++k) {
        const Stage *stage = &plan->stages[k];
        for (int i = 0; i < stage->n_reads; ++i) get_batch(fmus, &stage->reads[i], row, t);
        for (int i = 0; i < stage->n_writes; ++i) set_batch(fmus, &stage->writes[i], row, t);
    }
}

static void set_start(Fmu *fmus, const StartValue *s)
{
    Fmu *fmu = &fmus[s->component];
    if (s->type == 'R') {
        fmi2Real value = s->value;
        check(fmu, "fmi2SetReal", 0.0, fmu->set_real(fmu->instance, &s->vr, 1, &value));
    } else if (s->type == 'I') {
        fmi2Integer value = (fmi2Integer)s->value;
        check(fmu, "fmi2SetInteger", 0.0, fmu->set_integer(fmu->instance, &s->vr, 1, &value));
    } else {
        fmi2Boolean value = s->value != 0.0;
        check(fmu, "fmi2SetBoolean", 0.0, fmu->set_boolean(fmu->instance, &s->vr, 1, &value));
    }
}

static void write_row(FILE *out, double t, const double *row, int n)
{
    fprintf(out, "%.17g", t);
    for (int i = 0; i < n; ++i) fprintf(out, ",%.17g", row[i]);
    fputs("\r\n", out);
}

/* Communication point k, as harness.cosim.options.RunOptions.time computes it. */
static double time_at(int k, int n_steps, double start, double step, double stop)
{
    return k >= n_steps ? stop : start + k * step;
}

static int run(int argc, char **argv)
{
    if (argc < 6) fail("usage: cosim_host run PLAN STEP STOP OUT BINARY...");
    Plan plan;
    memset(&plan, 0, sizeof plan);
    read_plan(argv[2], &plan);
    double step = strtod(argv[3], NULL), stop = strtod(argv[4], NULL), start = 0.0;
    if (!(step > 0.0) || !isfinite(step) || !(stop > start) || !isfinite(stop))
        fail("STEP must be > 0 and STOP > 0, got %s and %s", argv[3], argv[4]);
    if (argc - 6 != plan.n_components)
        fail("the plan has %d components, %d binaries given", plan.n_components, argc - 6);
    Fmu *fmus = allocate((size_t)plan.n_components, sizeof *fmus);
    fmi2CallbackFunctions *callbacks = allocate((size_t)plan.n_components, sizeof *callbacks);
    for (int i = 0; i < plan.n_components; ++i) {
        load(&fmus[i], argv[6 + i]);
        snprintf(fmus[i].name, sizeof fmus[i].name, "%s", plan.names[i]);
        callbacks[i] = callbacks_for(&fmus[i]);
        fmus[i].instance = fmus[i].instantiate(plan.names[i], fmi2CoSimulation, plan.guids[i], "", &callbacks[i],
                                               fmi2False, fmi2True);
        if (fmus[i].instance == NULL) fail("fmi2Instantiate of '%s' failed: %s", plan.names[i], fmus[i].last_message);
    }
    double n = (stop - start) / step;
    int n_steps = (int)ceil(n - 1e-9);
    if (n_steps < 1) n_steps = 1;
    for (int i = 0; i < plan.n_components; ++i) {
        check(&fmus[i], "fmi2SetupExperiment", start,
              fmus[i].setup_experiment(fmus[i].instance, fmi2False, 0.0, start, fmi2True, stop));
        for (int j = 0; j < plan.n_starts; ++j)
            if (plan.starts[j].component == i) set_start(fmus, &plan.starts[j]);
    }
    for (int i = 0; i < plan.n_components; ++i)
        check(&fmus[i], "fmi2EnterInitializationMode", start, fmus[i].enter_initialization(fmus[i].instance));
    double *row = allocate((size_t)plan.n_columns, sizeof *row);
    exchange(fmus, &plan, row, start);
    for (int i = 0; i < plan.n_components; ++i)
        check(&fmus[i], "fmi2ExitInitializationMode", start, fmus[i].exit_initialization(fmus[i].instance));
    FILE *out = NULL;
    if (strcmp(argv[5], "-") != 0) {
        out = fopen(argv[5], "wb");
        if (out == NULL) fail("cannot write %s", argv[5]);
        fputs("time", out);
        for (int i = 0; i < plan.n_columns; ++i) fprintf(out, ",%s", plan.columns[i]);
        fputs("\r\n", out);
    }
    for (int k = 0; k <= n_steps; ++k) {
        double t = time_at(k, n_steps, start, step, stop);
        exchange(fmus, &plan, row, t);
        for (int i = 0; i < plan.n_extra; ++i) get_batch(fmus, &plan.extras[i], row, t);
        if (out != NULL) write_row(out, t, row, plan.n_columns);
        if (k == n_steps) break;
        double h = time_at(k + 1, n_steps, start, step, stop) - t;
        for (int i = 0; i < plan.n_components; ++i)
            check(&fmus[i], "fmi2DoStep", t, fmus[i].do_step(fmus[i].instance, t, h, fmi2True));
    }
    if (out != NULL) fclose(out);
    for (int i = 0; i < plan.n_components; ++i) {
        check(&fmus[i], "fmi2Terminate", stop, fmus[i].terminate(fmus[i].instance));
        fmus[i].free_instance(fmus[i].instance);
        library_close(fmus[i].library);
    }
    return 0;
}

/* ------------------------------------------------------------------ bad calls */
static void report(Fmu *fmu, const char *call, fmi2Status status)
{
    printf("%s\t%s\t%s\n", call, status_label(status), fmu->last_message);
    fmu->last_message[0] = '\0';
}

static int bad_calls(int argc, char **argv)
{
    if (argc != 6) fail("usage: cosim_host badcalls BINARY GUID RESOURCES REAL_INPUT_VR");
    Fmu fmu;
    load(&fmu, argv[2]);
    snprintf(fmu.name, sizeof fmu.name, "host");
    fmi2CallbackFunctions callbacks = callbacks_for(&fmu);
    fmi2ValueReference input = (fmi2ValueReference)strtoul(argv[5], NULL, 10), unknown = 1000000;
    fmi2Component wrong = fmu.instantiate("host", fmi2CoSimulation, "{not-this-fmu}", argv[4], &callbacks, fmi2False,
                                          fmi2True);
    report(&fmu, "fmi2Instantiate(wrong GUID)", wrong == NULL ? fmi2Error : fmi2OK);
    fmu.instance = fmu.instantiate("host", fmi2CoSimulation, argv[3], argv[4], &callbacks, fmi2False, fmi2True);
    if (fmu.instance == NULL) fail("fmi2Instantiate failed: %s", fmu.last_message);
    fmi2Real nan_value = NAN, value = 0.0;
    report(&fmu, "fmi2SetReal(input, NaN)", fmu.set_real(fmu.instance, &input, 1, &nan_value));
    report(&fmu, "fmi2GetReal(unknown vr)", fmu.get_real(fmu.instance, &unknown, 1, &value));
    report(&fmu, "fmi2SetReal(unknown vr)", fmu.set_real(fmu.instance, &unknown, 1, &value));
    report(&fmu, "fmi2DoStep(before initialisation)", fmu.do_step(fmu.instance, 0.0, 0.01, fmi2True));
    report(&fmu, "fmi2SetupExperiment", fmu.setup_experiment(fmu.instance, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    report(&fmu, "fmi2EnterInitializationMode", fmu.enter_initialization(fmu.instance));
    report(&fmu, "fmi2ExitInitializationMode", fmu.exit_initialization(fmu.instance));
    report(&fmu, "fmi2DoStep(h = 0)", fmu.do_step(fmu.instance, 0.0, 0.0, fmi2True));
    report(&fmu, "fmi2DoStep(h = -0.001)", fmu.do_step(fmu.instance, 0.0, -0.001, fmi2True));
    report(&fmu, "fmi2DoStep(h = inf)", fmu.do_step(fmu.instance, 0.0, INFINITY, fmi2True));
    report(&fmu, "fmi2SetReal(input, -inf)", fmu.set_real(fmu.instance, &input, 1, &(fmi2Real){-INFINITY}));
    report(&fmu, "fmi2DoStep(h = 0.01)", fmu.do_step(fmu.instance, 0.0, 0.01, fmi2True));
    report(&fmu, "fmi2Terminate", fmu.terminate(fmu.instance));
    fmu.free_instance(fmu.instance);
    library_close(fmu.library);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc >= 2 && strcmp(argv[1], "run") == 0) return run(argc, argv);
    if (argc >= 2 && strcmp(argv[1], "badcalls") == 0) return bad_calls(argc, argv);
    fputs("usage: cosim_host run PLAN STEP STOP OUT BINARY...\n"
          "       cosim_host badcalls BINARY GUID RESOURCES REAL_INPUT_VR\n", stderr);
    return 2;
}
