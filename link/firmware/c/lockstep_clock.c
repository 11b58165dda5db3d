/* lockstep_clock.c: the SITL's clock from the bench's packets (docs/firmware.md, "Lockstep").
 *
 * Part of quadcosim, not of Betaflight: it holds and calls none of Betaflight's code. It is a
 * preloaded library (LD_PRELOAD, as libfaketime is) that replaces five C-library calls of the
 * SITL's process (clock_gettime, nanosleep, sendto, recvfrom, select) so that the firmware's
 * main loop runs on a simulated clock, one motor packet per state packet:
 *
 * - the main thread's CLOCK_MONOTONIC is simulated: each read moves it READ_STEP_NS, each
 *   nanosleep the time asked (no real sleep); the thread that reads the state packets is told
 *   the packet's own timestamp, so the SITL's rate estimate (deltaSim / time between packets)
 *   is exactly 1 and its clock is the bench's;
 * - when the main thread sends a motor packet (UDP to PORT_MOTORS) it stops until the next
 *   state packet has been taken in whole (its thread is back waiting for the next one) and the
 *   RC packet of the same timestamp is in (its thread back waiting too); a main thread that
 *   sends nothing stops HORIZON_NS of simulated time after it was let go;
 * - the packets' threads write what they read only while the main thread is stopped, each
 *   thread one packet per stop: a packet that comes while the main thread runs, or a second
 *   one in the same stop, waits for its next stop (a release ends the stop at once, before the
 *   main thread wakes), so a bench one packet ahead cannot fold two packets into one stop.
 *
 * So what the main loop does between two packets depends on the packets alone, not on the
 * wall clock or on how the three threads happen to be scheduled. Other clocks, and every other
 * thread's sleeps, are the real ones (the CLI's TCP thread keeps real time).
 *
 * SIGUSR1 ends the lockstep for good: the main thread runs on on the real clock (its time goes
 * on from where it was), so its CLI answers again (the bench asks it for the arming-disable
 * flags when a flight fails). It also makes
 * the firmware's stdout line-buffered (as `stdbuf -oL`, whose own preload would replace it).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <netinet/in.h>
#include <pthread.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#define PORT_MOTORS 9002
#define PORT_STATE 9003
#define PORT_RC 9004
#define READ_STEP_NS 250LL            /* simulated time one clock read of the main loop takes */
#define HORIZON_NS 20000000LL         /* the main thread stops this long after it was let go */
#define BOOT_HORIZON_NS 5000000000LL  /* ... and, before the first state packet, at this time */
#define WAIT_S 10                     /* a wait for another thread that ends anyway (no hang) */
#define MAX_FD 4096
#define NS_PER_S 1000000000LL

enum role { ROLE_OTHER = 0, ROLE_STATE = 1, ROLE_RC = 2 };

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t changed = PTHREAD_COND_INITIALIZER;
static long long main_ns = 0;               /* the main thread's simulated time */
static long long horizon_ns = BOOT_HORIZON_NS;
static int main_stopped = 0;
static unsigned long long stops = 0;        /* how often the main thread stopped */
static unsigned long long releases = 0;     /* how often the main thread was let go */
static int state_seen = 0;                  /* a state packet came */
static double rc_done_stamp = -1.0;         /* the newest RC packet taken in whole */
static int fd_port[MAX_FD];                 /* bound port + 1 of each socket, 0: not looked up */
static volatile sig_atomic_t free_running = 0; /* SIGUSR1 came: the real clock from now on */
static long long free_offset_ns = 0;        /* main_ns - the real clock, from then on */
static int free_offset_set = 0;
#define FREE_POLL_NS 50000000L              /* a stopped main thread looks for SIGUSR1 so often */

static __thread int role = ROLE_OTHER;
static __thread int is_main = -1;
static __thread double packet_stamp = 0.0;  /* the packet this thread took in last */
static __thread int release_due = 0;        /* the state thread owes the main thread a release */
static __thread int rc_due = 0;
static __thread unsigned long long taken_stop = 0; /* the stop this thread's last packet came in */

static int (*real_clock_gettime)(clockid_t, struct timespec *);
static int (*real_nanosleep)(const struct timespec *, struct timespec *);
static ssize_t (*real_sendto)(int, const void *, size_t, int, const struct sockaddr *, socklen_t);
static ssize_t (*real_recvfrom)(int, void *, size_t, int, struct sockaddr *, socklen_t *);
static int (*real_select)(int, fd_set *, fd_set *, fd_set *, struct timeval *);

static void on_free_run(int signal_number) {
    (void)signal_number;
    free_running = 1;
}

__attribute__((constructor)) static void resolve(void) {
    real_clock_gettime = dlsym(RTLD_NEXT, "clock_gettime");
    real_nanosleep = dlsym(RTLD_NEXT, "nanosleep");
    real_sendto = dlsym(RTLD_NEXT, "sendto");
    real_recvfrom = dlsym(RTLD_NEXT, "recvfrom");
    real_select = dlsym(RTLD_NEXT, "select");
    setvbuf(stdout, NULL, _IOLBF, 0); /* the firmware's log is whole up to its last line */
    struct sigaction action;
    memset(&action, 0, sizeof action);
    action.sa_handler = on_free_run;
    sigaction(SIGUSR1, &action, NULL);
}

static long long real_ns(void) {
    struct timespec now;
    real_clock_gettime(CLOCK_MONOTONIC, &now);
    return (long long)now.tv_sec * NS_PER_S + now.tv_nsec;
}

static int main_thread(void) {
    if (is_main < 0) is_main = (pid_t)syscall(SYS_gettid) == getpid();
    return is_main;
}

static int bound_port(int fd) {
    if (fd < 0 || fd >= MAX_FD) return 0;
    if (fd_port[fd] == 0) {
        struct sockaddr_in address;
        socklen_t size = sizeof address;
        int port = 0;
        if (getsockname(fd, (struct sockaddr *)&address, &size) == 0 &&
            address.sin_family == AF_INET)
            port = ntohs(address.sin_port);
        fd_port[fd] = port + 1;
    }
    return fd_port[fd] - 1;
}

/* Wait on `changed` (lock held) for at most WAIT_S; 0 when the time is up. */
static int wait_changed(const struct timespec *until) {
    return pthread_cond_timedwait(&changed, &lock, until) != ETIMEDOUT;
}

static struct timespec wait_deadline(void) {
    struct timespec until;
    real_clock_gettime(CLOCK_REALTIME, &until);
    until.tv_sec += WAIT_S;
    return until;
}

/* The main thread (lock held) stops until it is let go (or SIGUSR1 comes). */
static void stop_main(void) {
    unsigned long long seen = releases;
    stops++;
    main_stopped = 1;
    pthread_cond_broadcast(&changed);
    while (releases == seen && !free_running) {
        struct timespec until;
        real_clock_gettime(CLOCK_REALTIME, &until);
        until.tv_nsec += FREE_POLL_NS;
        if (until.tv_nsec >= NS_PER_S) {
            until.tv_sec += 1;
            until.tv_nsec -= NS_PER_S;
        }
        pthread_cond_timedwait(&changed, &lock, &until);
    }
    main_stopped = 0;
}

/* The main thread's time moves step_ns (lock held), stopping at the horizon. */
static void advance(long long step_ns) {
    if (free_running) {
        if (!free_offset_set) free_offset_ns = main_ns - real_ns(), free_offset_set = 1;
        long long now_ns = real_ns() + free_offset_ns;
        if (now_ns > main_ns) main_ns = now_ns;
        return;
    }
    long long target = main_ns + step_ns;
    while (target > horizon_ns && !free_running) {
        target -= horizon_ns - main_ns;
        main_ns = horizon_ns;
        stop_main();
    }
    if (!free_running) main_ns = target;
}

/* A packet's thread (lock held) waits for a stop of the main thread it took no packet in
 * yet: then what it writes lands between two of the main loop's steps, the same ones every
 * run, however early the packet came. */
static void wait_main_stopped(void) {
    struct timespec until = wait_deadline();
    while (!(main_stopped && stops != taken_stop) && !free_running)
        if (!wait_changed(&until)) {
            fprintf(stderr, "[lockstep_clock] the main thread did not stop within %d s\n", WAIT_S);
            return;
        }
    taken_stop = stops;
}

int clock_gettime(clockid_t clock, struct timespec *time) {
    if (clock != CLOCK_MONOTONIC) return real_clock_gettime(clock, time);
    long long now_ns;
    if (role == ROLE_STATE) {
        now_ns = (long long)(packet_stamp * NS_PER_S + 0.5);
    } else {
        pthread_mutex_lock(&lock);
        if (main_thread()) advance(READ_STEP_NS);
        now_ns = main_ns;
        pthread_mutex_unlock(&lock);
    }
    time->tv_sec = now_ns / NS_PER_S;
    time->tv_nsec = now_ns % NS_PER_S;
    return 0;
}

int nanosleep(const struct timespec *asked, struct timespec *left) {
    if (!main_thread() || free_running) return real_nanosleep(asked, left);
    pthread_mutex_lock(&lock);
    advance((long long)asked->tv_sec * NS_PER_S + asked->tv_nsec);
    pthread_mutex_unlock(&lock);
    if (left != NULL) left->tv_sec = left->tv_nsec = 0;
    return 0;
}

ssize_t sendto(int fd, const void *data, size_t size, int flags, const struct sockaddr *to,
               socklen_t to_size) {
    const struct sockaddr_in *address = (const struct sockaddr_in *)to;
    if (!main_thread() || to == NULL || address->sin_family != AF_INET ||
        ntohs(address->sin_port) != PORT_MOTORS)
        return real_sendto(fd, data, size, flags, to, to_size);
    pthread_mutex_lock(&lock);
    ssize_t sent = (ssize_t)size; /* before the first state packet: dropped */
    if (state_seen) {
        pthread_mutex_unlock(&lock);
        sent = real_sendto(fd, data, size, flags, to, to_size);
        pthread_mutex_lock(&lock);
    }
    if (!free_running) stop_main();
    horizon_ns = main_ns + HORIZON_NS;
    pthread_mutex_unlock(&lock);
    return sent;
}

ssize_t recvfrom(int fd, void *data, size_t size, int flags, struct sockaddr *from,
                 socklen_t *from_size) {
    int port = bound_port(fd);
    if (port != PORT_STATE && port != PORT_RC)
        return real_recvfrom(fd, data, size, flags, from, from_size);
    char packet[512];
    size_t room = size < sizeof packet ? size : sizeof packet;
    ssize_t got = real_recvfrom(fd, packet, room, flags, from, from_size);
    if (got < (ssize_t)sizeof(double)) {
        if (got > 0) memcpy(data, packet, (size_t)got);
        return got;
    }
    pthread_mutex_lock(&lock);
    wait_main_stopped();
    memcpy(data, packet, (size_t)got);
    memcpy(&packet_stamp, packet, sizeof packet_stamp);
    if (port == PORT_STATE) {
        role = ROLE_STATE;
        state_seen = 1;
        release_due = 1;
    } else {
        role = ROLE_RC;
        rc_due = 1;
    }
    pthread_mutex_unlock(&lock);
    return got;
}

/* A packet's thread is back waiting for its next packet: the last one is taken in whole. */
int select(int count, fd_set *reads, fd_set *writes, fd_set *errors, struct timeval *timeout) {
    if (rc_due) {
        pthread_mutex_lock(&lock);
        rc_done_stamp = packet_stamp;
        rc_due = 0;
        pthread_cond_broadcast(&changed);
        pthread_mutex_unlock(&lock);
    } else if (release_due) {
        pthread_mutex_lock(&lock);
        struct timespec until = wait_deadline();
        while (rc_done_stamp < packet_stamp)
            if (!wait_changed(&until)) break; /* no RC packet of this time: go on without */
        release_due = 0;
        releases++;
        main_stopped = 0; /* the stop ends now, not when the main thread wakes */
        horizon_ns = main_ns + HORIZON_NS;
        pthread_cond_broadcast(&changed);
        pthread_mutex_unlock(&lock);
    }
    return real_select(count, reads, writes, errors, timeout);
}
