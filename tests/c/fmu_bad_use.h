/* What the FMU bad-use drivers (fmu2_bad_use.c, fmu3_bad_use.c) share: the last message the
   FMU logged, one output line per check, and the count of the FMU code's allocations while
   `watching` (the drivers are linked with -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc). */
#ifndef FMU_BAD_USE_H
#define FMU_BAD_USE_H

#include <stdio.h>
#include <stdlib.h>

static char last[1024];
static int watching, allocations;

void *__real_malloc(size_t size);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t size);
void *__wrap_malloc(size_t size);
void *__wrap_calloc(size_t n, size_t size);
void *__wrap_realloc(void *p, size_t size);

void *__wrap_malloc(size_t size)
{
    allocations += watching;
    return __real_malloc(size);
}

void *__wrap_calloc(size_t n, size_t size)
{
    allocations += watching;
    return __real_calloc(n, size);
}

void *__wrap_realloc(void *p, size_t size)
{
    allocations += watching;
    return __real_realloc(p, size);
}

/* "<check> <status> <the last message logged>", and the message forgotten */
static void report(const char *check, int status)
{
    printf("%s %d %s\n", check, status, last);
    last[0] = 0;
}

#endif
