/*
 * tc_daqp_arena.h -- force-included into DAQP's sources (gcc -include): their malloc, calloc
 * and free are served from a fixed arena inside the controller's workspace, so a step never
 * touches the heap. The arena is reset before every QP (DAQP frees all it took by the end of
 * daqp_quadprog); free is a no-op. An exhausted arena returns NULL and is reported.
 */
#ifndef TC_DAQP_ARENA_H
#define TC_DAQP_ARENA_H
#include <stdlib.h>
#include <string.h>

void *tc_arena_malloc(size_t n);
void *tc_arena_calloc(size_t count, size_t n);
void tc_arena_free(void *p);

#define malloc(n) tc_arena_malloc(n)
#define calloc(c, n) tc_arena_calloc((c), (n))
#define free(p) tc_arena_free(p)
#endif
