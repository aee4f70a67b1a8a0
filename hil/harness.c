/* featherstar hardware-in-the-loop harness: runs the firmware ELF, unmodified, in simavr.
 *
 *   featherstar-hil FIRMWARE.elf --log EDGES.txt [--hx711] [--speed X]
 *   featherstar-hil FIRMWARE.elf --script SCRIPT --out OUT [--hx711]
 *
 * - UART0 is attached to a pseudo-terminal; its path is printed on stdout as "PTY /dev/pts/N".
 *   The harness pumps the pty itself, in the simulation's own thread, every simulated 0.1 ms:
 *   host bytes go into a 64 KiB buffer (when it is full the harness stops reading, so the
 *   kernel's pty buffer holds the writer back) and from there into the UART while it signals
 *   XON; the board's bytes go out through a 64 KiB buffer (dropped, and counted in the log, only
 *   if no host reads for that long). simavr's uart_pty part is not used: its thread raised UART
 *   interrupts while the simulation ran and wedged for good after one host write of about 520
 *   bytes (its 512-byte FIFO full), which no write size can do here.
 * - Every level change of the port B, C and D pins (except PD0/PD1, the UART) is written to the
 *   log as "E <cycle> <port><bit> <level>", with the simulated CPU cycle (16 MHz) it happened.
 * - Every byte the host sends is logged as "U <cycle> <byte>" when it reaches UART0, and every
 *   byte the board sends as "T <cycle> <byte>" when UART0 puts it out.
 * - --hx711 simulates an HX711 on PC3 (DOUT, A3) / PC4 (SCK, A4) at 80 samples/s; sample n has
 *   the value HX_BASE + HX_STEP * ((n % 16) - 8) and is logged as "H <cycle> <n> <value>".
 * - --speed X keeps the simulation at most X times real time (default 1; 0 = unthrottled); when the
 *   machine is too busy it runs slower and never races to catch up.
 * - SIGTERM/SIGINT flush the log and _exit.
 *
 * Scripted mode (--script, "-" for stdin; --out, "-" for stdout): no pty and no pacing; the
 * simulation runs as fast as it can, on the time base the script gives. Each SCRIPT line is
 *   <board_time_us> <hex bytes>   the host starts sending these bytes at that time
 *   <board_time_us> run           nothing sent: the simulation only runs to that time
 *   <board_time_us> end           run to that time and exit
 * and is answered, once the simulation has reached its time, by "@ <board_time_us>" in OUT
 * (flushed), so a driver can read the board's replies before it writes the next line (a FIRE
 * with the token of the ARM before it). Times must not go backwards. The host's bytes go one per
 * character time of 115200 baud 8N1 (F_CPU * 10 / 115200 cycles, rounded per byte from the
 * start of the send; a send that starts while an earlier one is still on the wire follows it):
 * byte i of a send at time t is received (the UART's RXC) at t + (i + 1) character times,
 * logged "R <cycle> <byte>". The harness puts each byte into the UART's receive FIFO at that
 * cycle itself, because simavr's own receive pump (UART_IRQ_INPUT) starts a byte only
 * cycles_per_byte after it is handed over and counts 11 bits for 8N1 (a parity bit that is not
 * there), so no spacing of hand-overs gives the wire's 86.8 us per character; a byte that finds
 * the FIFO still holding the one before (the firmware not reading for a character time) goes
 * through simavr's pump instead and is logged "L <cycle> <byte>". Every byte the board writes
 * to its UART is logged "T <cycle> <byte>" (the cycle of the write), with the E and H lines
 * above; the host's bytes are not logged as U lines.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "avr_extint.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_interrupts.h"
#include "sim_avr.h"
#include "sim_elf.h"

#define F_CPU 16000000UL
#define HX_PERIOD_CYCLES (F_CPU / 80)
#define HX_BASE 50000
#define HX_STEP 20000

DEFINE_FIFO(uint16_t, uart_fifo);

static avr_t *avr;
static FILE *logf;
static volatile sig_atomic_t stop_requested;
static uint8_t pin_state[3][8];
static double speed = 1.0;
static struct timespec wall0;

/* HX711 model */
static int hx_enabled;
static avr_irq_t *hx_dout;
static int32_t hx_value;      /* latched conversion being shifted out */
static int hx_bits;           /* bits shifted out of the current conversion; -1 none ready */
static uint32_t hx_n;         /* conversions so far */

static void pin_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  int port = (int)(intptr_t)param >> 3, bit = (int)(intptr_t)param & 7;
  uint8_t v = value ? 1 : 0;
  if (pin_state[port][bit] == v) return;
  pin_state[port][bit] = v;
  fprintf(logf, "E %llu %c%d %u\n", (unsigned long long)avr->cycle, 'B' + port, bit, v);
}

static void uart_rx_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  fprintf(logf, "U %llu %u\n", (unsigned long long)avr->cycle, value & 0xFF);
}

static void hx_sck_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  static uint32_t last;
  uint32_t v = value ? 1 : 0;
  if (v == last) return;
  last = v;
  if (!v || hx_bits < 0) return;
  if (hx_bits < 24) {
    avr_raise_irq(hx_dout, ((uint32_t)hx_value >> (23 - hx_bits)) & 1);
    hx_bits++;
  } else {
    /* 25th pulse: gain 128 for the next conversion; DOUT high until it is ready. */
    avr_raise_irq(hx_dout, 1);
    hx_bits = -1;
  }
}

static avr_cycle_count_t hx_convert(struct avr_t *a, avr_cycle_count_t when, void *param) {
  (void)a;
  (void)param;
  int32_t v = HX_BASE + HX_STEP * ((int32_t)(hx_n % 16) - 8);
  fprintf(logf, "H %llu %u %d\n", (unsigned long long)when, hx_n, v);
  hx_n++;
  if (hx_bits <= 0) { /* not in the middle of a read-out: new data ready */
    hx_value = v & 0xFFFFFF;
    hx_bits = 0;
    avr_raise_irq(hx_dout, 0);
  }
  return when + HX_PERIOD_CYCLES;
}

/* The pty pump: host -> rx_buf -> UART (while XON); UART -> tx_buf -> host. All of it runs in
 * the simulation thread (a cycle timer), so nothing races the simulated UART. */
#define PUMP_BUF (1 << 16)
#define PUMP_PERIOD_CYCLES (F_CPU / 10000) /* 0.1 ms: about one character at 115200 baud */
static int pty_master = -1, pty_slave = -1;
static char pty_name[128];
static avr_irq_t *uart_in;
static int uart_xon; /* the UART signals XON once its receiver is on */
static uint8_t rx_buf[PUMP_BUF], tx_buf[PUMP_BUF];
static size_t rx_head, rx_len, tx_head, tx_len;
static unsigned long long tx_dropped;

static void uart_xon_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  (void)param;
  uart_xon = 1;
}

static void uart_xoff_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  (void)param;
  uart_xon = 0;
}

static int scripted; /* --script: no pty, no pacing */

static void uart_tx_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)param;
  fprintf(logf, "T %llu %u\n", (unsigned long long)avr->cycle, value & 0xFF);
  if (scripted) return;
  if (tx_len == PUMP_BUF) {
    tx_dropped++;
    return;
  }
  tx_buf[(tx_head + tx_len) % PUMP_BUF] = (uint8_t)value;
  tx_len++;
}

static void pump_pty(void) {
  /* host -> buffer: read what fits (non-blocking); a full buffer leaves the rest in the kernel */
  while (rx_len < PUMP_BUF) {
    size_t tail = (rx_head + rx_len) % PUMP_BUF;
    size_t room = tail >= rx_head ? PUMP_BUF - tail : rx_head - tail;
    if (room > PUMP_BUF - rx_len) room = PUMP_BUF - rx_len;
    ssize_t r = read(pty_master, rx_buf + tail, room);
    if (r <= 0) break; /* EAGAIN: nothing more now (EIO cannot happen: the slave is held open) */
    rx_len += (size_t)r;
  }
  /* buffer -> UART while it has room; XOFF comes synchronously from inside avr_raise_irq */
  while (rx_len && uart_xon) {
    avr_raise_irq(uart_in, rx_buf[rx_head]);
    rx_head = (rx_head + 1) % PUMP_BUF;
    rx_len--;
  }
  /* board -> host */
  while (tx_len) {
    size_t chunk = tx_head + tx_len <= PUMP_BUF ? tx_len : PUMP_BUF - tx_head;
    ssize_t w = write(pty_master, tx_buf + tx_head, chunk);
    if (w <= 0) break; /* the host is not reading: keep the bytes for the next pass */
    tx_head = (tx_head + (size_t)w) % PUMP_BUF;
    tx_len -= (size_t)w;
  }
}

static avr_cycle_count_t pump_timer(struct avr_t *a, avr_cycle_count_t when, void *param) {
  (void)a;
  (void)param;
  pump_pty();
  return when + PUMP_PERIOD_CYCLES;
}

/* Open the pty (raw, non-blocking master) and wire it to UART0. The harness keeps the slave
 * open too, so the master never sees a hang-up between two host sessions. */
static int uart_attach(void) {
  if (openpty(&pty_master, &pty_slave, pty_name, NULL, NULL) < 0) return -1;
  struct termios tio;
  tcgetattr(pty_master, &tio);
  cfmakeraw(&tio);
  tcsetattr(pty_master, TCSANOW, &tio);
  fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~AVR_UART_FLAG_STDIO; /* binary frames, not text for stdout */
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_tx_hook, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), uart_xon_hook, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), uart_xoff_hook, NULL);
  avr_cycle_timer_register(avr, PUMP_PERIOD_CYCLES, pump_timer, NULL);
  return 0;
}

static double wall_seconds(void) {
  struct timespec now;
  clock_gettime(CLOCK_MONOTONIC, &now);
  return (now.tv_sec - wall0.tv_sec) + 1e-9 * (now.tv_nsec - wall0.tv_nsec);
}

/* Every simulated millisecond: flush the log now and then, keep to `speed` x real time. */
static avr_cycle_count_t pace(struct avr_t *a, avr_cycle_count_t when, void *param) {
  (void)a;
  (void)param;
  static unsigned ticks;
  if (++ticks % 20 == 0) fflush(logf);
  if (speed > 0) {
    double ahead = (double)when / F_CPU / speed - wall_seconds();
    if (ahead > 0.002) {
      struct timespec ts = {0, (long)(ahead * 1e9)};
      nanosleep(&ts, NULL);
    } else if (ahead < -0.005) {
      /* Fell behind (the machine is busy): do not race to catch up, which would make simulated
       * time pass faster than the host's; carry on at `speed` from here. */
      double lag = -ahead - 0.005;
      wall0.tv_sec += (time_t)lag;
      wall0.tv_nsec += (long)((lag - (double)(time_t)lag) * 1e9);
      if (wall0.tv_nsec >= 1000000000L) {
        wall0.tv_sec++;
        wall0.tv_nsec -= 1000000000L;
      }
    }
  }
  return when + F_CPU / 1000;
}

static void on_signal(int sig) {
  (void)sig;
  stop_requested = 1;
}

/* ---- scripted mode ------------------------------------------------------------------------ */
#define BAUD 115200ULL
#define SCRIPT_MAX (1 << 16) /* host bytes on the wire at once */
static avr_uart_t *uart0;
static uint64_t sc_at[SCRIPT_MAX]; /* receive cycle of each queued byte */
static uint8_t sc_byte[SCRIPT_MAX];
static size_t sc_head, sc_len;
static uint64_t wire_free; /* cycle at which the host's line is free for the next send */

static avr_uart_t *find_uart0(void) {
  for (avr_io_t *io = avr->io_port; io; io = io->next) {
    if (io->kind && !strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == '0') return (avr_uart_t *)io;
  }
  return NULL;
}

static avr_cycle_count_t sc_deliver(struct avr_t *a, avr_cycle_count_t when, void *param);

static void sc_arm_timer(void) {
  if (!sc_len) return;
  uint64_t at = sc_at[sc_head];
  avr_cycle_timer_register(avr, at > avr->cycle ? at - avr->cycle : 1, sc_deliver, NULL);
}

/* A host byte is received now: into the FIFO with RXC raised, as simavr's pump would after its
 * delay; or, if the firmware has not yet read the byte before, through the pump (late). */
static avr_cycle_count_t sc_deliver(struct avr_t *a, avr_cycle_count_t when, void *param) {
  (void)a;
  (void)param;
  while (sc_len && sc_at[sc_head] <= avr->cycle) {
    uint8_t b = sc_byte[sc_head];
    sc_head = (sc_head + 1) % SCRIPT_MAX;
    sc_len--;
    if (avr_regbit_get(avr, uart0->rxen) && uart_fifo_isempty(&uart0->input) &&
        !avr_regbit_get(avr, uart0->rxc.raised)) {
      uart_fifo_write(&uart0->input, b);
      uart0->rxc_raise_time = when;
      uart0->rx_cnt = 0;
      avr_raise_interrupt(avr, &uart0->rxc);
      fprintf(logf, "R %llu %u\n", (unsigned long long)when, b);
    } else {
      avr_raise_irq(uart_in, b);
      fprintf(logf, "L %llu %u\n", (unsigned long long)when, b);
    }
  }
  sc_arm_timer();
  return 0;
}

static void sc_send(uint64_t start, const char *hex) {
  uint64_t t0 = start > wire_free ? start : wire_free;
  int was_idle = sc_len == 0;
  size_t i = 0;
  for (const char *p = hex; p[0] && p[1] && sc_len < SCRIPT_MAX; p += 2) {
    while (*p == ' ') p++;
    if (!p[0] || !p[1]) break;
    unsigned v;
    if (sscanf(p, "%2x", &v) != 1) break;
    size_t k = (sc_head + sc_len) % SCRIPT_MAX;
    sc_at[k] = t0 + (i + 1) * F_CPU * 10ULL / BAUD;
    sc_byte[k] = (uint8_t)v;
    sc_len++;
    i++;
  }
  wire_free = t0 + i * F_CPU * 10ULL / BAUD;
  if (was_idle) sc_arm_timer();
}

static int run_to(uint64_t cycle) {
  while (avr->cycle < cycle) {
    int state = avr_run(avr);
    if (state == cpu_Done || state == cpu_Crashed) return state;
  }
  return cpu_Running;
}

static int run_script(FILE *script) {
  uart0 = find_uart0();
  if (!uart0) {
    fprintf(stderr, "featherstar-hil: no UART0 in this core\n");
    return 1;
  }
  /* binary frames, not text for stdout; and no usleep when the firmware polls an idle UART */
  uart0->flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_tx_hook, NULL);
  char line[SCRIPT_MAX * 2 + 64];
  int state = cpu_Running;
  while (fgets(line, sizeof line, script)) {
    unsigned long long t_us;
    int used = 0;
    if (line[0] == '#' || sscanf(line, "%llu %n", &t_us, &used) < 1) continue;
    char *rest = line + used;
    rest[strcspn(rest, "\r\n")] = 0;
    uint64_t at = t_us * (F_CPU / 1000000);
    state = run_to(at);
    if (state != cpu_Running) break;
    if (!strcmp(rest, "end")) break;
    if (strcmp(rest, "run")) sc_send(at, rest);
    fprintf(logf, "@ %llu\n", t_us);
    fflush(logf);
  }
  fprintf(logf, "# end cycle %llu state %d\n", (unsigned long long)avr->cycle, state);
  fflush(logf);
  return state == cpu_Crashed ? 3 : 0;
}

static void usage(void) {
  fprintf(stderr, "usage: featherstar-hil FIRMWARE.elf --log FILE [--hx711] [--speed X]\n"
                  "       featherstar-hil FIRMWARE.elf --script SCRIPT --out OUT [--hx711]\n");
  _exit(2);
}

int main(int argc, char **argv) {
  const char *elf = NULL, *log_path = NULL, *script_path = NULL;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--log") && i + 1 < argc) log_path = argv[++i];
    else if (!strcmp(argv[i], "--out") && i + 1 < argc) log_path = argv[++i];
    else if (!strcmp(argv[i], "--script") && i + 1 < argc) script_path = argv[++i];
    else if (!strcmp(argv[i], "--hx711")) hx_enabled = 1;
    else if (!strcmp(argv[i], "--speed") && i + 1 < argc) speed = atof(argv[++i]);
    else if (argv[i][0] == '-') usage();
    else elf = argv[i];
  }
  if (!elf || !log_path) usage();
  scripted = script_path != NULL;
  FILE *script = NULL;
  if (scripted) {
    script = strcmp(script_path, "-") ? fopen(script_path, "r") : stdin;
    if (!script) {
      fprintf(stderr, "featherstar-hil: cannot open %s: %s\n", script_path, strerror(errno));
      return 1;
    }
  }
  logf = strcmp(log_path, "-") ? fopen(log_path, "w") : stdout;
  if (!logf) {
    fprintf(stderr, "featherstar-hil: cannot open %s: %s\n", log_path, strerror(errno));
    return 1;
  }
  setvbuf(logf, NULL, _IOFBF, 1 << 16);
  fprintf(logf, "# featherstar-hil log: E cycle pin level | H cycle n value | U cycle byte | T cycle byte; F_CPU %lu\n", F_CPU);

  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(elf, &fw) != 0) {
    fprintf(stderr, "featherstar-hil: cannot read firmware %s\n", elf);
    return 1;
  }
  strcpy(fw.mmcu, "atmega328p");
  fw.frequency = F_CPU;
  avr = avr_make_mcu_by_name(fw.mmcu);
  if (!avr) {
    fprintf(stderr, "featherstar-hil: simavr has no atmega328p core\n");
    return 1;
  }
  avr_init(avr);
  avr_load_firmware(avr, &fw);
  avr->frequency = F_CPU;
  avr->log = 1;
  /* D2/D3 driven low would otherwise re-trigger INT0/INT1 level interrupts every cycle. */
  avr_extint_set_strict_lvl_trig(avr, 0, 0);
  avr_extint_set_strict_lvl_trig(avr, 1, 0);

  for (int port = 0; port < 3; port++) {
    for (int bit = 0; bit < 8; bit++) {
      if (port == 2 && bit < 2) continue; /* PD0/PD1: UART */
      avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B' + port), bit);
      avr_irq_register_notify(irq, pin_hook, (void *)(intptr_t)(port * 8 + bit));
    }
  }
  if (hx_enabled) {
    hx_dout = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('C'), 3);
    hx_bits = -1;
    avr_raise_irq(hx_dout, 1);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('C'), 4), hx_sck_hook, NULL);
    avr_cycle_timer_register(avr, HX_PERIOD_CYCLES, hx_convert, NULL);
  }

  if (scripted) {
    int rc = run_script(script);
    fclose(logf);
    _exit(rc);
  }
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT), uart_rx_hook, NULL);
  if (uart_attach() != 0) {
    fprintf(stderr, "featherstar-hil: cannot open a pseudo-terminal: %s\n", strerror(errno));
    return 1;
  }
  printf("PTY %s\n", pty_name);
  fflush(stdout);

  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  clock_gettime(CLOCK_MONOTONIC, &wall0);
  avr_cycle_timer_register(avr, F_CPU / 1000, pace, NULL);

  int state = cpu_Running;
  while (!stop_requested) {
    state = avr_run(avr);
    if (state == cpu_Done || state == cpu_Crashed) break;
  }
  fprintf(logf, "# end cycle %llu state %d tx_dropped %llu\n", (unsigned long long)avr->cycle, state, tx_dropped);
  fflush(logf);
  fclose(logf);
  fflush(stdout);
  _exit(state == cpu_Crashed ? 3 : 0);
}
