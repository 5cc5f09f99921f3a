/* Names, meanings and remedies of error, fault and state codes, and the state acceptance check (from the .def tables).
 * SPDX-License-Identifier: MIT */
#include "fcproto/codes.h"

#include "fcproto/messages.h"

typedef struct code_text {
    const char *name, *meaning, *remedy;
    uint8_t wire;
} code_text_t;

static const code_text_t k_errors[] = {
#define FCP_ERROR(v, NAME, wire, meaning, remedy, field, detail) [v] = {#NAME, meaning, remedy, wire},
#include "fcproto/errors.def"
#undef FCP_ERROR
};

static const code_text_t k_faults[] = {
#define FCP_FAULT(v, NAME, meaning, remedy, detail) [v] = {#NAME, meaning, remedy, 0},
#include "fcproto/faults.def"
#undef FCP_FAULT
};

static const code_text_t k_states[] = {
#define FCP_STATE(v, NAME, doc) [v] = {#NAME, doc, "", 0},
#include "fcproto/states.def"
#undef FCP_STATE
};

static const code_text_t k_unknown = {"UNKNOWN", "Code not defined in this protocol version",
                                      "Update the host software to the device's protocol version", 0};

static const code_text_t *lookup(const code_text_t *tab, size_t count, unsigned v)
{
    return (v < count && tab[v].name != NULL) ? &tab[v] : &k_unknown;
}

#define COUNT(a) (sizeof(a) / sizeof((a)[0]))
#define ERR(e)   lookup(k_errors, COUNT(k_errors), (unsigned)(e))
#define FLT(f)   lookup(k_faults, COUNT(k_faults), (unsigned)(f))
#define STA(s)   lookup(k_states, COUNT(k_states), (unsigned)(s))

const char *fcp_err_name(fcp_err_t err)
{
    return ERR(err)->name;
}
const char *fcp_err_meaning(fcp_err_t err)
{
    return ERR(err)->meaning;
}
const char *fcp_err_remedy(fcp_err_t err)
{
    return ERR(err)->remedy;
}
bool fcp_err_on_wire(fcp_err_t err)
{
    return ERR(err)->wire != 0;
}

const char *fcp_fault_name(fcp_fault_t fault)
{
    return FLT(fault)->name;
}
const char *fcp_fault_meaning(fcp_fault_t fault)
{
    return FLT(fault)->meaning;
}
const char *fcp_fault_remedy(fcp_fault_t fault)
{
    return FLT(fault)->remedy;
}

const char *fcp_state_name(fcp_state_t state)
{
    return STA(state)->name;
}
const char *fcp_state_doc(fcp_state_t state)
{
    return STA(state)->meaning;
}

bool fcp_state_accepts(fcp_state_t state, uint8_t msg_id)
{
    const fcp_msg_info_t *mi = fcp_msg_info(msg_id);
    if (mi == NULL || mi->dir != FCP_DIR_REQUEST || (unsigned)state >= FCP_STATE_COUNT_) {
        return false;
    }
    return (mi->accept & (1u << (unsigned)state)) != 0;
}

static const fcp_cfg_info_t k_cfg[] = {
#define FCP_CFG(key, NAME, unit, lo, hi, def, doc) {key, #NAME, unit, lo, hi, def, doc},
#include "fcproto/config.def"
#undef FCP_CFG
};

bool fcp_cfg_lookup(uint16_t key, fcp_cfg_info_t *info)
{
    for (size_t i = 0; i < COUNT(k_cfg); i++) {
        if (k_cfg[i].key == key) {
            *info = k_cfg[i];
            return true;
        }
    }
    unsigned axis = ((unsigned)key - 0x1000u) >> 8, field = key & 0xFFu;
    const fcp_msg_info_t *ca = fcp_msg_info(FCP_MSG_CONFIGURE_AXIS);
    if (key < 0x1000u || axis >= FCP_MAX_AXES || field == 0 || ca == NULL || field >= ca->field_count) {
        return false;
    }
    const fcp_field_info_t *f = &ca->fields[field];
    info->key = key;
    info->name = f->name;
    info->unit = f->unit;
    info->min = f->min;
    info->max = (int64_t)f->max;
    info->def = 0;
    info->doc = f->doc;
    return true;
}
