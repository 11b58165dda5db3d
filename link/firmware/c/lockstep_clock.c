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
 * - the packets' threads write what they read only while the main thread is stopped.
 *
 * So what the main loop does between two packets depends on the packets alone, not on the
 * wall clock or on how the three threads happen to be scheduled. Other clocks, and every other
 * thread's sleeps, are the real ones (the CLI's TCP thread keeps real time). It also makes
 * the firmware's stdout line-buffered (as `stdbuf -oL`, whose own preload would replace it).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <netinet/in.h>
#include <pthread.h>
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
#define WAIT_S 2                      /* a wait for another thread that ends anyway (no hang) */
#define MAX_FD 4096
#define NS_PER_S 1000000000LL

enum role { ROLE_OTHER = 0, ROLE_STATE = 1, ROLE_RC = 2 };

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t changed = PTHREAD_COND_INITIALIZER;
static long long main_ns = 0;               /* the main thread's simulated time */
static long long horizon_ns = BOOT_HORIZON_NS;
static int main_stopped = 0;
static unsigned long long releases = 0;     /* how often the main thread was let go */
static int state_seen = 0;                  /* a state packet came */
static double rc_done_stamp = -1.0;         /* the newest RC packet taken in whole */
static int fd_port[MAX_FD];                 /* bound port + 1 of each socket, 0: not looked up */

static __thread int role = ROLE_OTHER;
static __thread int is_main = -1;
static __thread double packet_stamp = 0.0;  /* the packet this thread took in last */
static __thread int release_due = 0;        /* the state thread owes the main thread a release */
static __thread int rc_due = 0;

static int (*real_clock_gettime)(clockid_t, struct timespec *);
static int (*real_nanosleep)(const struct timespec *, struct timespec *);
static ssize_t (*real_sendto)(int, const void *, size_t, int, const struct sockaddr *, socklen_t);
static ssize_t (*real_recvfrom)(int, void *, size_t, int, struct sockaddr *, socklen_t *);
static int (*real_select)(int, fd_set *, fd_set *, fd_set *, struct timeval *);

__attribute__((constructor)) static void resolve(void) {
    real_clock_gettime = dlsym(RTLD_NEXT, "clock_gettime");
    real_nanosleep = dlsym(RTLD_NEXT, "nanosleep");
    real_sendto = dlsym(RTLD_NEXT, "sendto");
    real_recvfrom = dlsym(RTLD_NEXT, "recvfrom");
    real_select = dlsym(RTLD_NEXT, "select");
    setvbuf(stdout, NULL, _IOLBF, 0); /* the firmware's log is whole up to its last line */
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

/* The main thread (lock held) stops until it is let go. */
static void stop_main(void) {
    unsigned long long seen = releases;
    main_stopped = 1;
    pthread_cond_broadcast(&changed);
    while (releases == seen) pthread_cond_wait(&changed, &lock);
    main_stopped = 0;
}

/* The main thread's time moves step_ns (lock held), stopping at the horizon. */
static void advance(long long step_ns) {
    long long target = main_ns + step_ns;
    while (target > horizon_ns) {
        target -= horizon_ns - main_ns;
        main_ns = horizon_ns;
        stop_main();
    }
    main_ns = target;
}

/* A packet's thread (lock held) waits for the main thread to stop: then what it writes
 * lands between two of the main loop's steps, the same ones every run. */
static void wait_main_stopped(void) {
    struct timespec until = wait_deadline();
    while (!main_stopped)
        if (!wait_changed(&until)) {
            fprintf(stderr, "[lockstep_clock] the main thread did not stop within %d s\n", WAIT_S);
            return;
        }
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
    if (!main_thread()) return real_nanosleep(asked, left);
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
    stop_main();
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
        horizon_ns = main_ns + HORIZON_NS;
        pthread_cond_broadcast(&changed);
        pthread_mutex_unlock(&lock);
    }
    return real_select(count, reads, writes, errors, timeout);
}
