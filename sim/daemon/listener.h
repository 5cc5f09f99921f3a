/* listener: the daemon's Unix socket — created mode 0600, never over a live socket, removed on exit.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_LISTENER_H
#define FCSIM_LISTENER_H

#include <stddef.h>
#include <sys/types.h>

/** A listening socket and the identity of the file it created. */
struct listener {
    int fd;
    char path[108];
    dev_t dev;
    ino_t ino;
};

/** Create and listen on `path`. A stale socket (nobody accepts on it) is replaced; a live one, or any other kind of
 *  file, is refused. Returns 0, or -1 with a one-line reason in err[errlen]. */
int listener_open(struct listener *l, const char *path, char *err, size_t errlen);

/** Close and remove the socket file (only if it is still the one we created). */
void listener_close(struct listener *l);

#endif
