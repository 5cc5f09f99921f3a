/* listener: bind with umask 077 + chmod 0600, probe an existing path before replacing it, unlink by inode.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "listener.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

static int fill_addr(struct sockaddr_un *addr, const char *path)
{
    memset(addr, 0, sizeof *addr);
    addr->sun_family = AF_UNIX;
    if (strlen(path) >= sizeof addr->sun_path) {
        return -1;
    }
    strcpy(addr->sun_path, path);
    return 0;
}

/* An existing file at path: 0 if it may be replaced (a stale socket, now removed), -1 with a reason otherwise. */
static int check_existing(const char *path, const struct sockaddr_un *addr, char *err, size_t errlen)
{
    struct stat st;
    if (lstat(path, &st) != 0) {
        if (errno == ENOENT) {
            return 0;
        }
        snprintf(err, errlen, "cannot inspect %s: %s", path, strerror(errno));
        return -1;
    }
    if (!S_ISSOCK(st.st_mode)) {
        snprintf(err, errlen, "%s exists and is not a socket; refusing to replace it", path);
        return -1;
    }
    int probe = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (probe < 0) {
        snprintf(err, errlen, "socket: %s", strerror(errno));
        return -1;
    }
    int rc = connect(probe, (const struct sockaddr *)addr, sizeof *addr);
    int saved = errno;
    close(probe);
    if (rc == 0) {
        snprintf(err, errlen, "%s is in use by a running simulator; stop it or choose another --socket", path);
        return -1;
    }
    if (saved != ECONNREFUSED) {
        snprintf(err, errlen, "cannot probe %s: %s", path, strerror(saved));
        return -1;
    }
    if (unlink(path) != 0 && errno != ENOENT) {
        snprintf(err, errlen, "cannot remove stale socket %s: %s", path, strerror(errno));
        return -1;
    }
    return 0;
}

int listener_open(struct listener *l, const char *path, char *err, size_t errlen)
{
    struct sockaddr_un addr;
    memset(l, 0, sizeof *l);
    l->fd = -1;
    if (fill_addr(&addr, path) != 0) {
        snprintf(err, errlen, "socket path too long: %s", path);
        return -1;
    }
    if (check_existing(path, &addr, err, errlen) != 0) {
        return -1;
    }
    int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0) {
        snprintf(err, errlen, "socket: %s", strerror(errno));
        return -1;
    }
    mode_t old = umask(0077);
    int rc = bind(fd, (const struct sockaddr *)&addr, sizeof addr);
    int saved = errno;
    umask(old);
    struct stat st;
    if (rc != 0) {
        snprintf(err, errlen, "cannot create %s: %s", path, strerror(saved));
    } else if (chmod(path, 0600) != 0 || stat(path, &st) != 0) {
        snprintf(err, errlen, "cannot set mode 0600 on %s: %s", path, strerror(errno));
        unlink(path);
        rc = -1;
    } else if (listen(fd, 16) != 0) {
        snprintf(err, errlen, "listen on %s: %s", path, strerror(errno));
        unlink(path);
        rc = -1;
    }
    if (rc != 0) {
        close(fd);
        return -1;
    }
    l->fd = fd;
    strcpy(l->path, path);
    l->dev = st.st_dev;
    l->ino = st.st_ino;
    return 0;
}

void listener_close(struct listener *l)
{
    struct stat st;
    if (l->fd >= 0) {
        close(l->fd);
    }
    l->fd = -1;
    if (l->path[0] && lstat(l->path, &st) == 0 && st.st_dev == l->dev && st.st_ino == l->ino) {
        unlink(l->path);
    }
    l->path[0] = '\0';
}
