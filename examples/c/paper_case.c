/* The paper case (Choi, Lee and Thompson 1998) through flexarm's C interface:
 * the plant of examples/choi1998.toml driven by the shipped Hamiltonian law,
 * both handles of libflexarm_ffi, for the scenario's 15 s. Prints the final
 * normal force (N) with %.17g: it equals `flexarm run examples/choi1998.toml`'s
 * normal_force_final_n to the bit.
 *
 *   cargo build --release -p flexarm-ffi
 *   cc -std=c99 -Wall -o paper_case examples/c/paper_case.c \
 *      -I crates/flexarm-ffi/include -L target/release -lflexarm_ffi \
 *      -Wl,-rpath,"$PWD/target/release"
 *   ./paper_case examples/choi1998.toml [ROWS.csv]
 *
 * With ROWS.csv it also writes, for every control period, the sample's time,
 * joint angles and normal force and the torques the law chose for the period
 * (columns t, theta_1, theta_2, normal_force, tau_1, tau_2). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flexarm.h"

/* Reads a whole file into a malloc'd buffer; NULL on failure. */
static char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    char *buf = NULL;
    size_t cap = 0, n = 0;
    for (;;) {
        if (n == cap) {
            cap = cap ? 2 * cap : 65536;
            char *grown = realloc(buf, cap);
            if (!grown) { free(buf); fclose(f); return NULL; }
            buf = grown;
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0) break;
    }
    fclose(f);
    *len = n;
    return buf;
}

/* Prints a failed call's status and the message its handle keeps. */
static int fail(const char *call, FlexarmStatus status, const void *handle) {
    fprintf(stderr, "%s: %s: %s\n", call, flexarm_status_name(status), flexarm_last_error(handle));
    return 1;
}

int main(int argc, char **argv) {
    const char *path = argc > 1 ? argv[1] : "examples/choi1998.toml";
    FILE *rows = NULL;
    if (argc > 2 && !(rows = fopen(argv[2], "w"))) { perror(argv[2]); return 1; }

    size_t len = 0;
    char *text = read_file(path, &len);
    if (!text) { perror(path); return 1; }

    FlexarmScenario *scenario = NULL;
    FlexarmStatus st = flexarm_scenario_new(&scenario);
    if (st != FLEXARM_OK) return fail("flexarm_scenario_new", st, NULL);
    st = flexarm_scenario_parse(scenario, text, len, path);
    free(text);
    if (st != FLEXARM_OK) return fail("flexarm_scenario_parse", st, scenario);

    FlexarmController *controller = NULL;
    FlexarmPlant *plant = NULL;
    st = flexarm_controller_new(scenario, "hamiltonian", &controller);
    if (st != FLEXARM_OK) return fail("flexarm_controller_new", st, scenario);
    st = flexarm_plant_new(scenario, &plant);
    if (st != FLEXARM_OK) return fail("flexarm_plant_new", st, scenario);

    FlexarmSensors sensors;
    FlexarmTorques torques;
    FlexarmState state;
    flexarm_sensors_init(&sensors);
    flexarm_torques_init(&torques);
    flexarm_state_init(&state);

    if (rows) fprintf(rows, "t,theta_1,theta_2,normal_force,tau_1,tau_2\n");
    /* The sample at the start of the first period, then one law step and one
     * plant step per period until the plant's run is over. */
    st = flexarm_plant_sensors(plant, &sensors);
    if (st != FLEXARM_OK) return fail("flexarm_plant_sensors", st, plant);
    for (;;) {
        st = flexarm_plant_state(plant, &state);
        if (st != FLEXARM_OK) return fail("flexarm_plant_state", st, plant);
        if (state.finished) break;
        st = flexarm_controller_step(controller, &sensors, &torques);
        if (st != FLEXARM_OK) return fail("flexarm_controller_step", st, controller);
        if (rows)
            fprintf(rows, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", sensors.t, sensors.a[0], sensors.a[1],
                    sensors.normal_force, torques.tau[0], torques.tau[1]);
        st = flexarm_plant_step(plant, &torques, &sensors);
        if (st != FLEXARM_OK) return fail("flexarm_plant_step", st, plant);
    }
    if (rows) fclose(rows);

    printf("t = %.17g s\n", sensors.t);
    printf("normal force = %.17g N\n", sensors.normal_force);

    flexarm_plant_free(plant);
    flexarm_controller_free(controller);
    flexarm_scenario_free(scenario);
    return 0;
}
