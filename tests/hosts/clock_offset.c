/* LD_PRELOAD shim for the tests across hosts: a process whose wall clock is off.
 *
 * CLOCK_REALTIME (clock_gettime, gettimeofday, time) reads PNEUMO_CLOCK_OFFSET_NS nanoseconds
 * ahead (negative: behind) of the system's; the monotonic clocks are untouched. Python's
 * time.time(), rcutils' ROS time (the twin's stamps) and Fast DDS's source timestamps all read
 * it, as on a computer whose clock is set wrong. The waits with an absolute CLOCK_REALTIME
 * deadline (pthread_cond_timedwait, pthread_mutex_timedlock, sem_timedwait, the clockwait
 * variants) get the deadline shifted back, since the kernel measures them on its own clock:
 * without that, every such wait would last the offset longer. Built by tests/hosts/hostlib.py.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <semaphore.h>
#include <stdlib.h>
#include <sys/time.h>
#include <time.h>

static long long offset_ns;
static int (*real_clock_gettime)(clockid_t, struct timespec *);

__attribute__((constructor)) static void init(void)
{
    const char *text = getenv("PNEUMO_CLOCK_OFFSET_NS");
    offset_ns = text ? atoll(text) : 0;
    real_clock_gettime = (int (*)(clockid_t, struct timespec *))dlsym(RTLD_NEXT, "clock_gettime");
}

static void shift(struct timespec *ts)
{
    long long ns = (long long)ts->tv_sec * 1000000000LL + ts->tv_nsec + offset_ns;
    ts->tv_sec = ns / 1000000000LL;
    ts->tv_nsec = ns % 1000000000LL;
}

int clock_gettime(clockid_t id, struct timespec *ts)
{
    if (!real_clock_gettime)
        init();
    int result = real_clock_gettime(id, ts);
    if (result == 0 && (id == CLOCK_REALTIME || id == CLOCK_REALTIME_COARSE))
        shift(ts);
    return result;
}

int gettimeofday(struct timeval *tv, void *tz)
{
    struct timespec ts;
    (void)tz;
    if (clock_gettime(CLOCK_REALTIME, &ts) != 0)
        return -1;
    if (tv) {
        tv->tv_sec = ts.tv_sec;
        tv->tv_usec = ts.tv_nsec / 1000;
    }
    return 0;
}

time_t time(time_t *out)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    if (out)
        *out = ts.tv_sec;
    return ts.tv_sec;
}

static struct timespec unshifted(const struct timespec *abstime)
{
    long long ns = (long long)abstime->tv_sec * 1000000000LL + abstime->tv_nsec - offset_ns;
    struct timespec ts = {ns / 1000000000LL, ns % 1000000000LL};
    return ts;
}

int pthread_cond_timedwait(pthread_cond_t *cond, pthread_mutex_t *mutex,
                           const struct timespec *abstime)
{
    static int (*real)(pthread_cond_t *, pthread_mutex_t *, const struct timespec *);
    if (!real)
        real = (int (*)(pthread_cond_t *, pthread_mutex_t *, const struct timespec *))
            dlsym(RTLD_NEXT, "pthread_cond_timedwait");
    struct timespec ts = unshifted(abstime);
    return real(cond, mutex, &ts);
}

int pthread_cond_clockwait(pthread_cond_t *cond, pthread_mutex_t *mutex, clockid_t clock,
                           const struct timespec *abstime)
{
    static int (*real)(pthread_cond_t *, pthread_mutex_t *, clockid_t, const struct timespec *);
    if (!real)
        real = (int (*)(pthread_cond_t *, pthread_mutex_t *, clockid_t,
                        const struct timespec *))dlsym(RTLD_NEXT, "pthread_cond_clockwait");
    struct timespec ts = clock == CLOCK_REALTIME ? unshifted(abstime) : *abstime;
    return real(cond, mutex, clock, &ts);
}

int pthread_mutex_timedlock(pthread_mutex_t *mutex, const struct timespec *abstime)
{
    static int (*real)(pthread_mutex_t *, const struct timespec *);
    if (!real)
        real = (int (*)(pthread_mutex_t *, const struct timespec *))
            dlsym(RTLD_NEXT, "pthread_mutex_timedlock");
    struct timespec ts = unshifted(abstime);
    return real(mutex, &ts);
}

int pthread_mutex_clocklock(pthread_mutex_t *mutex, clockid_t clock,
                            const struct timespec *abstime)
{
    static int (*real)(pthread_mutex_t *, clockid_t, const struct timespec *);
    if (!real)
        real = (int (*)(pthread_mutex_t *, clockid_t, const struct timespec *))
            dlsym(RTLD_NEXT, "pthread_mutex_clocklock");
    struct timespec ts = clock == CLOCK_REALTIME ? unshifted(abstime) : *abstime;
    return real(mutex, clock, &ts);
}

int sem_timedwait(sem_t *sem, const struct timespec *abstime)
{
    static int (*real)(sem_t *, const struct timespec *);
    if (!real)
        real = (int (*)(sem_t *, const struct timespec *))dlsym(RTLD_NEXT, "sem_timedwait");
    struct timespec ts = unshifted(abstime);
    return real(sem, &ts);
}

int sem_clockwait(sem_t *sem, clockid_t clock, const struct timespec *abstime)
{
    static int (*real)(sem_t *, clockid_t, const struct timespec *);
    if (!real)
        real = (int (*)(sem_t *, clockid_t, const struct timespec *))
            dlsym(RTLD_NEXT, "sem_clockwait");
    struct timespec ts = clock == CLOCK_REALTIME ? unshifted(abstime) : *abstime;
    return real(sem, clock, &ts);
}
