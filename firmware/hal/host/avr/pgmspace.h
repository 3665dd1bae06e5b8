/* avr/pgmspace.h for host builds of the application code (make linkhost): flash tables are
 * ordinary constants there. */
#ifndef TRT_HOST_PGMSPACE_H
#define TRT_HOST_PGMSPACE_H
#include <stdint.h>
#define PROGMEM
#define pgm_read_word(p) (*(const uint16_t *)(p))
#define pgm_read_byte(p) (*(const uint8_t *)(p))
#endif
