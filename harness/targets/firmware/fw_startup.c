/* Startup of the firmware: the vector table (initial stack pointer, reset and fault
 * handlers) and the reset handler, which enables the FPU (CPACR: full access to CP10 and
 * CP11, then DSB and ISB, before any floating-point instruction), copies .data from flash
 * to RAM, zeroes .bss and calls main. A fault prints its status registers over
 * semihosting and stops the emulator with an error (qemu exits 1). */
#include <stdint.h>

#include "fw_semihost.h"

extern uint32_t __data_start[], __data_end[], __data_load[], __bss_start[], __bss_end[], __stack_top[];
int main(void);
void fw_reset(void) __attribute__((noreturn));
void fw_fault(void) __attribute__((noreturn));

#define CPACR (*(volatile uint32_t *)0xE000ED88u)
#define CFSR (*(volatile uint32_t *)0xE000ED28u)
#define HFSR (*(volatile uint32_t *)0xE000ED2Cu)

__attribute__((section(".isr_vector"), used))
static void (*const vectors[16])(void) = {
    (void (*)(void))(uintptr_t)__stack_top,
    fw_reset,
    fw_fault, fw_fault, fw_fault, fw_fault, fw_fault,    /* NMI, HardFault, MemManage, BusFault, UsageFault */
    0, 0, 0, 0,
    fw_fault, fw_fault, 0, fw_fault, fw_fault,           /* SVCall, DebugMonitor, PendSV, SysTick */
};

void fw_reset(void)
{
    CPACR |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    for (uint32_t *src = __data_load, *dst = __data_start; dst < __data_end;)
        *dst++ = *src++;
    for (uint32_t *dst = __bss_start; dst < __bss_end;)
        *dst++ = 0;
    fw_exit(main() == 0 ? FW_EXIT_OK : FW_EXIT_ERROR);
}

void fw_fault(void)
{
    fw_puts("FAULT CFSR ");
    fw_hex(CFSR, 8);
    fw_puts(" HFSR ");
    fw_hex(HFSR, 8);
    fw_puts("\n");
    fw_exit(FW_EXIT_ERROR);
}
