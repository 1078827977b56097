/*
 * A minimal frictiond hardware bridge in C, on the bridge SDK (sdk/README.md).
 *
 * Every hardware cycle it publishes a SensorSample and applies the TorqueCommand frictiond
 * answers. The robot is a simulated stand-in: --joints motors (default 7) with the Table I inertias and viscous
 * friction integrating the commanded motor torque, no links (so the joint torques are 0), and
 * brakes that hold the motors whenever no valid ACTIVE command is in force. A real bridge reads
 * its encoders and strain gauges in robot_read and drives its motors in robot_step.
 *
 *   bridge [--robot NAME] [--rate HZ] [--cycles N] [--lockstep]
 *
 * --lockstep: publish sample k, wait up to 1 s for the command with seq k, apply it for one
 * period (pair with `frictiond run --timing lockstep`; stamps are simulated time from 0, --rate
 * must be frictiond's timing.rate_hz). Default: real time, a fixed period on CLOCK_MONOTONIC,
 * the newest fresh command each tick, brakes after 20 periods without one.
 *
 * At the end (after --cycles, Ctrl-C or SIGTERM) it prints one line:
 *   bridge: samples N, commands N, answered N, unanswered N, active N, last mode ACTIVE
 * Exit codes: 0 clean stop, 1 SDK failure (with its message), 2 bad usage.
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "frictiond_bridge.h"

#define LOCKSTEP_TIMEOUT_NS 1000000000ULL /* frictiond's timing.lockstep_timeout_s */
#define STOP_POLL_NS 100000000ULL        /* how late a stop may be seen while waiting */
#define WATCHDOG_PERIODS 20 /* real time: brake after this many periods without a command */

static volatile sig_atomic_t stop;

static void on_signal(int sig) {
    (void)sig;
    stop = 1;
}

/* Simulated stand-in: J theta_m'' = u_m - f_v theta_m' per motor, brakes when no command. */
typedef struct {
    double dt;
    uint32_t n_joints; /* as robot.joints of frictiond's configuration */
    double theta_m[FRICTIOND_MAX_JOINTS], velocity[FRICTIOND_MAX_JOINTS];
    int braked;
    uint64_t acting_seq; /* the command acting until the next sample */
} robot;

static const double J[FRICTIOND_MAX_JOINTS] = {0.6504, 1.2681, 1.2681, 0.2984, 0.2984, 0.2984, 0.2984};
static const double F_V[FRICTIOND_MAX_JOINTS] = {5.640, 24.22, 27.15, 3.820, 3.160, 1.160, 1.770};

/* Encoders and strain gauges (here the simulated state; no links, so tau = 0). */
static frictiond_SensorSample robot_read(const robot *r, uint64_t seq, uint64_t stamp_ns) {
    frictiond_SensorSample s;
    memset(&s, 0, sizeof s);
    s.abi_version = FRICTIOND_ABI_VERSION;
    s.n_joints = r->n_joints;
    s.seq = seq;
    s.stamp_ns = stamp_ns;
    /* frictiond pairs the interval that ended now with the torque that acted over it. */
    s.applied_seq = r->acting_seq;
    memcpy(s.theta_m, r->theta_m, sizeof s.theta_m);
    s.status = r->braked ? FRICTIOND_STATUS_BRAKES : 0;
    return s;
}

/* Whether to apply `c`: ACTIVE, our ABI, our joints, every torque finite. */
static int usable(const robot *r, const frictiond_TorqueCommand *c) {
    if (c->mode != FRICTIOND_MODE_ACTIVE || c->abi_version != FRICTIOND_ABI_VERSION ||
        c->n_joints != r->n_joints)
        return 0;
    for (int i = 0; i < FRICTIOND_MAX_JOINTS; i++)
        if (!isfinite(c->u_m[i])) return 0;
    return 1;
}

/* One period under `c` (NULL: brakes), semi-implicit Euler. */
static void robot_step(robot *r, const frictiond_TorqueCommand *c) {
    r->braked = c == NULL;
    r->acting_seq = c == NULL ? FRICTIOND_APPLIED_NONE : c->seq;
    for (uint32_t i = 0; i < r->n_joints; i++) {
        if (r->braked) {
            r->velocity[i] = 0.0;
            continue;
        }
        double accel = (c->u_m[i] - F_V[i] * r->velocity[i]) / J[i];
        r->velocity[i] += accel * r->dt;
        r->theta_m[i] += r->velocity[i] * r->dt;
    }
}

typedef struct {
    uint64_t samples, commands, answered, active;
    int64_t last_mode;
} tally;

static void count(tally *t, const frictiond_TorqueCommand *c) {
    t->commands++;
    t->active += c->mode == FRICTIOND_MODE_ACTIVE;
    t->last_mode = c->mode;
}

static int failed(const char *call, int32_t status) {
    fprintf(stderr, "bridge: %s: %s\n", call, frictiond_bridge_last_error());
    (void)status;
    return 1;
}

static int run_lockstep(frictiond_bridge *b, robot *r, uint64_t cycles, tally *t) {
    uint64_t period_ns = (uint64_t)llround(r->dt * 1e9);
    for (uint64_t seq = 1; !stop && (cycles == 0 || seq <= cycles); seq++) {
        frictiond_SensorSample s = robot_read(r, seq, (seq - 1) * period_ns);
        int32_t st = frictiond_bridge_publish(b, &s);
        if (st != FRICTIOND_BRIDGE_OK) return failed("publish", st);
        t->samples++;
        /* Until frictiond first answers there is no limit: it may start later. The wait is
         * taken in slices of STOP_POLL_NS: a signal that lands between the check of `stop` and
         * the SDK's blocking call interrupts nothing, and the next slice sees it. */
        frictiond_TorqueCommand c;
        do {
            uint64_t timeout = t->answered ? LOCKSTEP_TIMEOUT_NS : STOP_POLL_NS;
            st = frictiond_bridge_wait_command(b, seq, timeout, &c);
        } while ((st == FRICTIOND_BRIDGE_INTERRUPTED || (st == FRICTIOND_BRIDGE_TIMEOUT && !t->answered)) &&
                 !stop);
        if (stop) break;
        if (st == FRICTIOND_BRIDGE_OK) {
            count(t, &c);
            t->answered += c.seq == seq;
            robot_step(r, usable(r, &c) ? &c : NULL);
        } else if (st == FRICTIOND_BRIDGE_TIMEOUT) {
            robot_step(r, NULL); /* the watchdog of a lockstep bridge: brake */
        } else {
            return failed("wait_command", st);
        }
    }
    return 0;
}

static void add_ns(struct timespec *t, uint64_t ns) {
    t->tv_nsec += (long)(ns % 1000000000ULL);
    t->tv_sec += (time_t)(ns / 1000000000ULL) + t->tv_nsec / 1000000000L;
    t->tv_nsec %= 1000000000L;
}

static uint64_t now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)t.tv_sec * 1000000000ULL + (uint64_t)t.tv_nsec;
}

static int run_realtime(frictiond_bridge *b, robot *r, uint64_t cycles, tally *t) {
    uint64_t period_ns = (uint64_t)llround(r->dt * 1e9);
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    frictiond_TorqueCommand applied;
    int have = 0, age = 0;
    uint64_t last_seq = 0;
    for (uint64_t seq = 1; !stop && (cycles == 0 || seq <= cycles); seq++) {
        frictiond_SensorSample s = robot_read(r, seq, now_ns());
        int32_t st = frictiond_bridge_publish(b, &s);
        if (st != FRICTIOND_BRIDGE_OK) return failed("publish", st);
        t->samples++;
        add_ns(&next, period_ns);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR && !stop) {
        }
        frictiond_TorqueCommand c;
        st = frictiond_bridge_newest_command(b, &c);
        if (st == FRICTIOND_BRIDGE_OK) {
            count(t, &c);
            if (c.seq > last_seq) {
                t->answered++; /* the newest answer; older ones were overwritten (buffer 1) */
                last_seq = c.seq;
            }
            have = usable(r, &c);
            applied = c;
            age = 0;
        } else if (st == FRICTIOND_BRIDGE_STALE) {
            count(t, &c); /* an ACTIVE command for an older sample: it must not act */
        } else if (st != FRICTIOND_BRIDGE_NO_COMMAND) {
            return failed("newest_command", st);
        }
        if (++age > WATCHDOG_PERIODS) have = 0;
        robot_step(r, have ? &applied : NULL);
    }
    return 0;
}

static int usage(const char *why) {
    fprintf(stderr, "bridge: %s\nusage: bridge [--robot NAME] [--rate HZ] [--cycles N] [--joints N] [--lockstep]\n", why);
    return 2;
}

int main(int argc, char **argv) {
    const char *robot_name = "sim";
    double rate = 1000.0;
    uint64_t cycles = 0;
    int lockstep = 0;
    unsigned long joints = FRICTIOND_MAX_JOINTS;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        char *end = NULL;
        if (strcmp(a, "--lockstep") == 0) {
            lockstep = 1;
        } else if (strcmp(a, "--robot") == 0 && v) {
            robot_name = v;
            i++;
        } else if (strcmp(a, "--rate") == 0 && v) {
            rate = strtod(v, &end);
            if (*end != '\0' || !(rate > 0.0) || !isfinite(rate)) return usage("--rate must be a positive number of Hz");
            i++;
        } else if (strcmp(a, "--joints") == 0 && v) {
            joints = strtoul(v, &end, 10);
            if (*end != '\0' || joints == 0 || joints > FRICTIOND_MAX_JOINTS)
                return usage("--joints must be 1 to FRICTIOND_MAX_JOINTS");
            i++;
        } else if (strcmp(a, "--cycles") == 0 && v) {
            cycles = strtoull(v, &end, 10);
            if (*end != '\0' || cycles == 0) return usage("--cycles must be a positive integer");
            i++;
        } else {
            return usage("unknown or incomplete argument");
        }
    }
    if (frictiond_bridge_abi_version() != FRICTIOND_ABI_VERSION) {
        fprintf(stderr, "bridge: the SDK speaks ABI v%u, this header v%d: rebuild against one SDK\n",
                frictiond_bridge_abi_version(), FRICTIOND_ABI_VERSION);
        return 1;
    }

    /* No SA_RESTART: a signal ends the SDK's waits, and the loops see `stop`. */
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    frictiond_bridge *b = NULL;
    int32_t st = frictiond_bridge_open(robot_name,
                                       lockstep ? FRICTIOND_BRIDGE_LOCKSTEP : FRICTIOND_BRIDGE_REALTIME, &b);
    if (st != FRICTIOND_BRIDGE_OK) {
        fprintf(stderr, "bridge: open robot %s: %s\n", robot_name, frictiond_bridge_last_error());
        return st == FRICTIOND_BRIDGE_ERR_INVALID_ARGUMENT ? 2 : 1;
    }
    fprintf(stderr, "bridge: robot %s, %g Hz, %s; services frictiond/%s/sensor, frictiond/%s/command\n",
            robot_name, rate, lockstep ? "lockstep" : "real time", robot_name, robot_name);

    robot r;
    memset(&r, 0, sizeof r);
    r.dt = 1.0 / rate;
    r.n_joints = (uint32_t)joints;
    r.braked = 1;
    tally t = {0, 0, 0, 0, -1};
    int rc = lockstep ? run_lockstep(b, &r, cycles, &t) : run_realtime(b, &r, cycles, &t);
    frictiond_bridge_close(b);

    static const char *modes[] = {"HOLD", "ACTIVE", "FAULT"};
    char mode[16];
    if (t.last_mode >= 0 && t.last_mode <= 2)
        snprintf(mode, sizeof mode, "%s", modes[t.last_mode]);
    else
        snprintf(mode, sizeof mode, "%lld", (long long)t.last_mode);
    printf("bridge: samples %llu, commands %llu, answered %llu, unanswered %llu, active %llu, last mode %s\n",
           (unsigned long long)t.samples, (unsigned long long)t.commands, (unsigned long long)t.answered,
           (unsigned long long)(t.samples - t.answered), (unsigned long long)t.active, mode);
    return rc;
}
