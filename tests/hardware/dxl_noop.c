/* dxl_noop.c - do-nothing stand-in for the Robotis dynamixel.c + dxl_hal.c, used only to
 * show that the generated CM-530 program compiles and links for the Cortex-M3 (the
 * Robotis SDK is not available in CI). Every call "succeeds".
 */
#include "dxl_api.h"

static int result = COMM_RXSUCCESS;

int dxl_initialize(int devIndex, int baudnum) { (void)devIndex; (void)baudnum; return 1; }
void dxl_terminate(void) {}
void dxl_set_txpacket_id(int id) { (void)id; }
void dxl_set_txpacket_instruction(int instruction) { (void)instruction; }
void dxl_set_txpacket_parameter(int index, int value) { (void)index; (void)value; }
void dxl_set_txpacket_length(int length) { (void)length; }
int dxl_get_rxpacket_error(int errbit) { (void)errbit; return 0; }
int dxl_get_rxpacket_length(void) { return 0; }
int dxl_get_rxpacket_parameter(int index) { (void)index; return 0; }
int dxl_makeword(int lowbyte, int highbyte) { return (lowbyte & 0xff) | ((highbyte & 0xff) << 8); }
int dxl_get_lowbyte(int word) { return word & 0xff; }
int dxl_get_highbyte(int word) { return (word >> 8) & 0xff; }
void dxl_tx_packet(void) {}
void dxl_rx_packet(void) {}
void dxl_txrx_packet(void) { result = COMM_RXSUCCESS; }
int dxl_get_result(void) { return result; }
void dxl_ping(int id) { (void)id; }
int dxl_read_byte(int id, int address) { (void)id; (void)address; return 0; }
void dxl_write_byte(int id, int address, int value) { (void)id; (void)address; (void)value; }
int dxl_read_word(int id, int address) { (void)id; (void)address; return 512; }
void dxl_write_word(int id, int address, int value) { (void)id; (void)address; (void)value; }
