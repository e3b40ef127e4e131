/* dxl_double.c - recording test double of the Robotis Dynamixel API (dxl_api.h) and of
 * board.h, for running the generated CM-530 program on a PC.
 *
 * Every call is written as one line to the file named by $DXL_LOG (stdout if unset):
 *   init DEV BAUDNUM | ping ID | read_word ID ADDR VALUE | read_byte ID ADDR VALUE
 *   write_byte ID ADDR VALUE | write_word ID ADDR VALUE | delay MS | print TEXT
 *   sync ADDR LEN ID B0 B1 .. (one group per servo, raw bytes) | raw ID LEN INST P..
 *   badsync ... (LEN field disagrees with the parameters) | halt CODE
 * Environment: DXL_PRESENT=18 comma-separated present positions (default 512 each),
 * DXL_MISSING=IDs that never answer, DXL_STOP_AFTER=N (board_start_pressed() returns 1
 * on its N-th call).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "board.h"
#include "dxl_api.h"

static FILE *out;
static unsigned char packet[256]; /* ID, LEN, INST, params */
static int result = COMM_RXSUCCESS;
static int present[256];
static int missing[256];
static long start_calls, stop_after = -1;

static void setup(void)
{
    const char *path, *text;
    int i;
    if (out)
        return;
    path = getenv("DXL_LOG");
    out = path ? fopen(path, "w") : stdout;
    if (!out) {
        perror("DXL_LOG");
        exit(90);
    }
    for (i = 0; i < 256; i++)
        present[i] = 512;
    text = getenv("DXL_PRESENT");
    for (i = 1; text && *text && i <= 18; i++) {
        present[i] = atoi(text);
        text = strchr(text, ',');
        if (text)
            text++;
    }
    text = getenv("DXL_MISSING");
    while (text && *text) {
        missing[atoi(text) & 0xff] = 1;
        text = strchr(text, ',');
        if (text)
            text++;
    }
    text = getenv("DXL_STOP_AFTER");
    if (text)
        stop_after = atol(text);
}

int dxl_initialize(int devIndex, int baudnum)
{
    setup();
    fprintf(out, "init %d %d\n", devIndex, baudnum);
    return 1;
}
void dxl_terminate(void) { fprintf(out, "terminate\n"); }
void dxl_set_txpacket_id(int id) { packet[0] = (unsigned char)id; }
void dxl_set_txpacket_instruction(int instruction) { packet[2] = (unsigned char)instruction; }
void dxl_set_txpacket_parameter(int index, int value)
{
    if (index < 0 || index > MAXNUM_TXPARAM) {
        fprintf(out, "badparam %d\n", index);
        return;
    }
    packet[3 + index] = (unsigned char)value;
}
void dxl_set_txpacket_length(int length) { packet[1] = (unsigned char)length; }
int dxl_get_rxpacket_error(int errbit) { (void)errbit; return 0; }
int dxl_get_rxpacket_length(void) { return 2; }
int dxl_get_rxpacket_parameter(int index) { (void)index; return 0; }
int dxl_makeword(int lowbyte, int highbyte) { return (lowbyte & 0xff) | ((highbyte & 0xff) << 8); }
int dxl_get_lowbyte(int word) { return word & 0xff; }
int dxl_get_highbyte(int word) { return (word >> 8) & 0xff; }
void dxl_tx_packet(void) {}
void dxl_rx_packet(void) {}

void dxl_txrx_packet(void)
{
    int i, nparams = packet[1] - 2;
    result = COMM_RXSUCCESS;
    if (packet[2] == INST_SYNC_WRITE && packet[0] == BROADCAST_ID) {
        int addr = packet[3], len = packet[4], n, k;
        n = (nparams - 2) / (len + 1);
        fprintf(out, (len + 1) * n + 4 == packet[1] && (nparams - 2) % (len + 1) == 0 ? "sync" : "badsync");
        fprintf(out, " %d %d", addr, len);
        for (k = 0; k < n; k++) {
            unsigned char *group = &packet[5 + k * (len + 1)];
            for (i = 0; i <= len; i++)
                fprintf(out, " %d", group[i]);
            if (addr == 30 && len >= 2) /* the "servo" goes to its goal */
                present[group[0]] = group[1] | (group[2] << 8);
        }
        fprintf(out, "\n");
        return;
    }
    fprintf(out, "raw %d %d %d", packet[0], packet[1], packet[2]);
    for (i = 0; i < nparams; i++)
        fprintf(out, " %d", packet[3 + i]);
    fprintf(out, "\n");
}

int dxl_get_result(void) { return result; }

void dxl_ping(int id)
{
    fprintf(out, "ping %d\n", id);
    result = missing[id & 0xff] ? COMM_RXTIMEOUT : COMM_RXSUCCESS;
}

int dxl_read_byte(int id, int address)
{
    result = missing[id & 0xff] ? COMM_RXTIMEOUT : COMM_RXSUCCESS;
    fprintf(out, "read_byte %d %d %d\n", id, address, 0);
    return 0;
}

int dxl_read_word(int id, int address)
{
    int value = address == 36 ? present[id & 0xff] : 0;
    result = missing[id & 0xff] ? COMM_RXTIMEOUT : COMM_RXSUCCESS;
    fprintf(out, "read_word %d %d %d\n", id, address, value);
    return value;
}

void dxl_write_byte(int id, int address, int value)
{
    fprintf(out, "write_byte %d %d %d\n", id, address, value);
    result = id == BROADCAST_ID ? COMM_RXSUCCESS : (missing[id & 0xff] ? COMM_RXTIMEOUT : COMM_RXSUCCESS);
}

void dxl_write_word(int id, int address, int value)
{
    fprintf(out, "write_word %d %d %d\n", id, address, value);
    result = COMM_RXSUCCESS;
}

void board_init(void) { setup(); fprintf(out, "board_init\n"); }
void mDelay(uint32_t ms) { fprintf(out, "delay %lu\n", (unsigned long)ms); }
void board_wait_start(void) { fprintf(out, "wait_start\n"); }
int board_start_pressed(void)
{
    start_calls++;
    return stop_after >= 0 && start_calls == stop_after;
}
void board_print(const char *text)
{
    fprintf(out, "print ");
    for (; *text; text++)
        if (*text != '\r' && *text != '\n')
            fputc(*text, out);
    fputc('\n', out);
}
void board_print_int(int value) { fprintf(out, "print %d\n", value); }
void board_halt(int code)
{
    fprintf(out, "halt %d\n", code);
    fclose(out);
    exit(code);
}
