/* Bad input through the C interface, from C: every case a status, never a
 * crash (compiled and run by tests/c_example.rs). Exits 0 when every check
 * holds; prints each check. argv[1]: a scenario file (examples/choi1998.toml). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flexarm.h"

static int failures = 0;

static void check(int ok, const char *what, FlexarmStatus st, const void *handle) {
    printf("%s %s (%s: %s)\n", ok ? "ok  " : "FAIL", what, flexarm_status_name(st), flexarm_last_error(handle));
    if (!ok) failures++;
}

int main(int argc, char **argv) {
    if (argc < 2) { fprintf(stderr, "usage: checks SCENARIO\n"); return 2; }
    FILE *f = fopen(argv[1], "rb");
    if (!f) { perror(argv[1]); return 2; }
    static char text[1 << 16];
    size_t len = fread(text, 1, sizeof text, f);
    fclose(f);

    FlexarmScenario *sc = NULL;
    FlexarmStatus st = flexarm_scenario_new(&sc);
    check(st == FLEXARM_OK, "a scenario handle", st, sc);

    const char *bad = "[controller]\nrate_hz = \"fast\"\n";
    st = flexarm_scenario_parse(sc, bad, strlen(bad), "bad.toml");
    check(st == FLEXARM_ERROR_SCENARIO && strstr(flexarm_last_error(sc), "controller.rate_hz") != NULL,
          "bad TOML: a scenario error naming the key", st, sc);
    st = flexarm_scenario_parse(sc, text, len, argv[1]);
    check(st == FLEXARM_OK, "the scenario parses", st, sc);

    FlexarmController *ctrl = NULL;
    FlexarmPlant *plant = NULL;
    st = flexarm_controller_new(sc, NULL, &ctrl);
    check(st == FLEXARM_OK, "a controller", st, sc);
    st = flexarm_plant_new(sc, &plant);
    check(st == FLEXARM_OK, "a plant", st, sc);
    if (failures) return 1;

    FlexarmSensors s;
    FlexarmTorques tau;
    flexarm_sensors_init(&s);
    flexarm_torques_init(&tau);
    st = flexarm_plant_sensors(plant, &s);
    check(st == FLEXARM_OK && s.dof == 4, "the plant's first sample (d = 4)", st, plant);

    st = flexarm_plant_step(NULL, &tau, &s);
    check(st == FLEXARM_ERROR_NULL, "a null plant handle", st, NULL);
    st = flexarm_controller_step(ctrl, NULL, &tau);
    check(st == FLEXARM_ERROR_NULL, "a null sensors pointer", st, ctrl);

    FlexarmSensors nan_sample = s;
    nan_sample.a_dot[1] = NAN;
    st = flexarm_controller_step(ctrl, &nan_sample, &tau);
    check(st == FLEXARM_ERROR_INVALID && strstr(flexarm_last_error(ctrl), "a_dot[1]") != NULL, "a NaN rate", st, ctrl);
    FlexarmTorques nan_tau = tau;
    nan_tau.tau[0] = NAN;
    st = flexarm_plant_step(plant, &nan_tau, &s);
    check(st == FLEXARM_ERROR_INVALID, "NaN torques", st, plant);

    FlexarmSensors small = s;
    small.size = 8;
    st = flexarm_controller_step(ctrl, &small, &tau);
    check(st == FLEXARM_ERROR_SIZE, "a wrong size", st, ctrl);
    FlexarmSensors later = s;
    later.version = FLEXARM_ABI_VERSION + 1;
    st = flexarm_plant_sensors(plant, &later);
    check(st == FLEXARM_ERROR_SIZE, "an unknown version", st, plant);

    st = flexarm_controller_step((FlexarmController *)plant, &s, &tau);
    check(st == FLEXARM_ERROR_HANDLE, "a plant handle given as a controller", st, plant);

    st = flexarm_controller_step(ctrl, &s, &tau);
    check(st == FLEXARM_OK && tau.tau[0] != 0.0, "a good step after the bad ones", st, ctrl);
    st = flexarm_plant_step(plant, &tau, &s);
    check(st == FLEXARM_OK && s.t > 0.0, "the plant steps", st, plant);

    /* Freed handles: the magic number is cleared before the memory goes back
     * to the allocator, so a call with a freed handle is refused while the
     * memory has not been reused (best effort: the memory is freed). */
    st = flexarm_controller_free(ctrl);
    check(st == FLEXARM_OK, "free the controller", st, NULL);
    st = flexarm_controller_step(ctrl, &s, &tau);
    check(st == FLEXARM_ERROR_HANDLE, "a freed controller", st, NULL);
    st = flexarm_controller_free(ctrl);
    check(st == FLEXARM_ERROR_HANDLE, "a double free", st, NULL);
    st = flexarm_plant_free(plant);
    check(st == FLEXARM_OK, "free the plant", st, NULL);
    st = flexarm_scenario_free(sc);
    check(st == FLEXARM_OK, "free the scenario", st, NULL);

    printf("%d failures\n", failures);
    return failures ? 1 : 0;
}
