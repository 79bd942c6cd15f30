/* LD_PRELOAD test shim: lets libserialport 0.1.1 open a pseudo-terminal, so the
 * libserialport transport the robot uses is tested against ardop-board-sim.
 * libserialport looks a port up in sysfs (/sys/class/tty/<name>, which a pty
 * does not have) and asks for modem lines (TIOCMGET, which a pty refuses).
 * The shim answers only those questions for /dev/pts/N and passes everything
 * else through; the bytes still flow through libserialport's own read/write. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

static const char kPtsSysfs[] = "/sys/class/tty/pts/";

int __lxstat(int version, const char* path, struct stat* buf) {
  static int (*real)(int, const char*, struct stat*);
  if (strncmp(path, kPtsSysfs, sizeof kPtsSysfs - 1) == 0) {
    memset(buf, 0, sizeof *buf);
    buf->st_mode = S_IFLNK | 0777;
    return 0;
  }
  if (!real) real = (int (*)(int, const char*, struct stat*))dlsym(RTLD_NEXT, "__lxstat");
  return real(version, path, buf);
}

ssize_t readlink(const char* path, char* out, size_t size) {
  static ssize_t (*real)(const char*, char*, size_t);
  if (strncmp(path, kPtsSysfs, sizeof kPtsSysfs - 1) == 0) {
    /* A native (not USB, not Bluetooth) port in sysfs terms. */
    const int n = snprintf(out, size, "../../devices/virtual/tty/%s", path + sizeof kPtsSysfs - 1);
    return n < 0 || (size_t)n >= size ? -1 : n;
  }
  if (!real) real = (ssize_t(*)(const char*, char*, size_t))dlsym(RTLD_NEXT, "readlink");
  return real(path, out, size);
}

static int is_pty(int fd) {
  struct stat st;
  return fstat(fd, &st) == 0 && S_ISCHR(st.st_mode) && major(st.st_rdev) >= 136 &&
         major(st.st_rdev) <= 143;
}

int ioctl(int fd, unsigned long request, ...) {
  static int (*real)(int, unsigned long, void*);
  va_list args;
  va_start(args, request);
  void* arg = va_arg(args, void*);
  va_end(args);
  if (is_pty(fd) &&
      (request == TIOCMGET || request == TIOCMBIS || request == TIOCMBIC || request == TIOCMSET)) {
    if (request == TIOCMGET) *(int*)arg = TIOCM_DTR | TIOCM_RTS | TIOCM_CTS | TIOCM_DSR;
    return 0;
  }
  if (!real) real = (int (*)(int, unsigned long, void*))dlsym(RTLD_NEXT, "ioctl");
  return real(fd, request, arg);
}
