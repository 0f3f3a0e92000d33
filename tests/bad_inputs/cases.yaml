# The bad-input catalogue: one malformed study per file, run through `cdr-study run`.
# file: {category, key (the key path the message must name; '' = top level),
#        word (a word of what was expected, in the message)}
# Every case must exit with code 2, one message naming the file, no traceback and no
# output folder. tests/test_reliability.py checks that every file here is listed.

syntax_unclosed_bracket.yaml: {category: syntax, key: '', word: syntax}
syntax_bad_indent.yaml: {category: syntax, key: '', word: syntax}
syntax_tab_indent.yaml: {category: syntax, key: '', word: syntax}
python_object_tag.yaml: {category: safety, key: '', word: tag}
python_name_tag.yaml: {category: safety, key: '', word: tag}
top_level_list.yaml: {category: wrong type, key: '', word: mapping}
empty_file.yaml: {category: missing key, key: name, word: missing}
duplicate_key.yaml: {category: syntax, key: scenario.duration, word: duplicate}
unknown_top_key.yaml: {category: unknown key, key: sweeep, word: unknown}
unknown_scenario_key.yaml: {category: unknown key, key: scenario.durration, word: unknown}
unknown_rig_key.yaml: {category: unknown key, key: scenario.rig.mas, word: unknown}
unknown_param.yaml: {category: unknown key, key: 'controllers[0].params.kq', word: unknown}
wrong_type_duration.yaml: {category: wrong type, key: scenario.duration, word: number}
wrong_type_controllers.yaml: {category: wrong type, key: controllers, word: list}
wrong_type_param.yaml: {category: wrong type, key: 'controllers[0].params.kp', word: number}
key_not_a_string.yaml: {category: wrong type, key: 'scenario[3]', word: string}
missing_name.yaml: {category: missing key, key: name, word: missing}
missing_reference.yaml: {category: missing key, key: scenario.reference, word: missing}
missing_controllers.yaml: {category: missing key, key: controllers, word: missing}
missing_duration.yaml: {category: missing key, key: scenario.duration, word: missing}
nan_duration.yaml: {category: non-finite, key: scenario.duration, word: finite}
inf_mass.yaml: {category: non-finite, key: scenario.rig.mass, word: finite}
nan_param.yaml: {category: non-finite, key: 'controllers[0].params.kp', word: finite}
inf_box.yaml: {category: non-finite, key: 'scenario.limits.box.upper[0]', word: finite}
negative_mass.yaml: {category: range, key: scenario.rig.mass, word: greater than 0}
zero_mass.yaml: {category: range, key: scenario.rig.mass, word: greater than 0}
negative_noise.yaml: {category: range, key: scenario.noise.position_std, word: greater than or equal to 0}
dt_zero.yaml: {category: timing, key: scenario.dt, word: greater than 0}
dt_negative.yaml: {category: timing, key: scenario.dt, word: greater than 0}
dt_longer_than_duration.yaml: {category: timing, key: scenario, word: longer than the duration}
too_many_steps.yaml: {category: timing, key: scenario, word: plant steps}
period_not_multiple_of_dt.yaml: {category: timing, key: scenario, word: whole multiple}
controller_period_not_multiple_of_dt.yaml: {category: timing, key: 'controllers[0].params.period', word: whole multiple}
box_inverted.yaml: {category: bounds, key: scenario.limits.box, word: exceeds upper}
box_wrong_length.yaml: {category: bounds, key: scenario.limits.box.upper, word: one per DOF}
tension_inverted.yaml: {category: bounds, key: scenario.limits.tension, word: exceeds upper}
tension_no_cap.yaml: {category: bounds, key: scenario.limits.tension, word: exactly one}
anchors_coincident.yaml: {category: geometry, key: 'scenario.rig.anchors[1]', word: 'coincides with rig.anchors[0]'}
anchors_fewer_than_dof.yaml: {category: geometry, key: scenario.rig, word: need at least 2}
frame_inverted.yaml: {category: geometry, key: scenario.rig, word: lower < upper}
reference_outside_frame.yaml: {category: geometry, key: scenario.reference, word: outside the frame}
x0_outside_frame.yaml: {category: geometry, key: scenario.x0, word: outside the frame}
reference_dof_mismatch.yaml: {category: geometry, key: scenario.reference, word: DOF}
sweep_key_does_not_exist.yaml: {category: sweep, key: sweep.grid.controller.params.kpp, word: unknown}
sweep_key_unknown_section.yaml: {category: sweep, key: sweep.grid.nosuch.key, word: unknown}
sweep_empty_values.yaml: {category: sweep, key: sweep.grid.rig.mass, word: at least 1}
sweep_empty_seeds.yaml: {category: sweep, key: sweep.seeds, word: at least 1}
sweep_zip_unequal.yaml: {category: sweep, key: sweep.zip.duration, word: equal lengths}
sweep_bad_value.yaml: {category: sweep, key: sweep.grid.rig.mass, word: greater than 0}
sweep_unknown_label.yaml: {category: sweep, key: 'sweep.grid.Z:rig.mass', word: label 'Z'}
unknown_controller.yaml: {category: controller, key: 'controllers[0].name', word: unknown controller}
module_does_not_import.yaml: {category: controller, key: 'controllers[0].name', word: cannot import}
module_has_no_class.yaml: {category: controller, key: 'controllers[0].name', word: has no attribute}
module_class_not_a_controller.yaml: {category: controller, key: 'controllers[0].name', word: not a subclass}
label_used_twice.yaml: {category: controller, key: 'controllers[1].label', word: used twice}
name_parent_dir.yaml: {category: safety, key: name, word: start with '.'}
name_absolute_path.yaml: {category: safety, key: name, word: pattern}
name_traversal.yaml: {category: safety, key: name, word: pattern}
scenario_name_traversal.yaml: {category: safety, key: scenario.name, word: file name}
extends_missing.yaml: {category: missing key, key: extends, word: no such file}
not_utf8.yaml: {category: syntax, key: '', word: UTF-8}

# ---- second pass (issue 13). Optional fields: 'file' = the study file to run when it is not
# the entry's own name, 'args' = extra command-line arguments, 'names' = what the message
# names before the key ('--set' for an override; default the study file). A 'key' of null
# means the message names no key (a command-line argument).
# Silently wrong values: YAML 1.1 booleans are not numbers; a key is swept once.
bool_duration_yes.yaml: {category: boolean as number, key: scenario.duration, word: boolean}
bool_gain_on.yaml: {category: boolean as number, key: 'controllers[0].params.kp', word: boolean}
bool_in_list.yaml: {category: boolean as number, key: 'scenario.limits.box.upper[0]', word: boolean}
bool_sweep_value.yaml: {category: boolean as number, key: sweep.grid.rig.mass, word: boolean}
bool_x0.yaml: {category: boolean as number, key: 'scenario.x0[1]', word: boolean}
bool_seed.yaml: {category: boolean as number, key: scenario.seed, word: boolean}
set_bool_duration: {category: boolean as number, file: set_targets.yaml, args: [--set, scenario.duration=yes], names: --set, key: scenario.duration, word: boolean}
set_bool_gain: {category: boolean as number, file: set_targets.yaml, args: [--set, 'controllers[0].params.kd=off'], names: --set, key: 'controllers[0].params.kd', word: boolean}
sweep_key_twice_grid_zip.yaml: {category: sweep, key: sweep.zip.rig.mass, word: swept twice}
sweep_seed_twice.yaml: {category: sweep, key: sweep.seeds, word: swept twice}
sweep_key_twice_spelling.yaml: {category: sweep, key: sweep.zip.limits.box.upper.0, word: swept twice}
sweep_key_prefix_twice.yaml: {category: sweep, key: sweep.zip.limits.box.upper, word: swept twice}
sweep_case_and_grid.yaml: {category: sweep, key: 'sweep.cases[0].set.rig.mass', word: would be lost}
set_sweep_twice: {category: sweep, file: sweep_size_ok.yaml, args: [--set, 'sweep.zip.rig.mass=[1.0, 2.0]'], key: sweep.zip.rig.mass, names: --set, word: swept twice}
# Hangs and resource exhaustion: every limit has a message.
alias_bomb.yaml: {category: resources, key: x_anchors, word: aliases}
deep_nesting.yaml: {category: resources, key: '', word: nested too deeply}
deep_nesting_mapping.yaml: {category: resources, key: description.a, word: levels deep}
huge_integer.yaml: {category: resources, key: scenario.duration, word: digits}
long_integer.yaml: {category: resources, key: scenario.duration, word: digits}
sweep_too_large.yaml: {category: resources, key: sweep, word: 'at most 20,000'}
extends_chain_too_long.yaml: {category: resources, key: extends, word: extends chain}
jobs_zero: {category: resources, file: set_targets.yaml, args: [--jobs, '0'], key: null, names: '', word: 'from 1 to'}
jobs_huge: {category: resources, file: set_targets.yaml, args: [--jobs, '99999999999999999999999'], key: null, names: '', word: 'from 1 to'}
jobs_not_a_number: {category: resources, file: set_targets.yaml, args: [--jobs, lots], key: null, names: '', word: whole number}
timeout_negative: {category: resources, file: set_targets.yaml, args: [--timeout, '-1'], key: null, names: '', word: '>= 0'}
set_alias_bomb: {category: resources, file: set_targets.yaml, args: [--set, 'description=[&a [1,1,1,1,1,1,1,1,1,1], &b [*a,*a,*a,*a,*a,*a,*a,*a,*a,*a], &c [*b,*b,*b,*b,*b,*b,*b,*b,*b,*b], &d [*c,*c,*c,*c,*c,*c,*c,*c,*c,*c], &e [*d,*d,*d,*d,*d,*d,*d,*d,*d,*d], [*e,*e,*e,*e,*e,*e,*e,*e,*e,*e]]'], names: --set, key: description, word: aliases}
# Late or misleading messages: found at load, named as what they are.
mpc_unknown_solver.yaml: {category: controller, key: 'controllers[0].params', word: unknown QP solver}
mpc_tension_unknown_solver.yaml: {category: controller, key: 'controllers[0].params', word: unknown QP solver}
mpc_active_set_bad_option.yaml: {category: controller, key: 'controllers[0].params', word: max_iterations}
mpc_osqp_bad_option.yaml: {category: controller, key: 'controllers[0].params', word: eps_absolute}
mpc_qpsolvers_bad_option.yaml: {category: controller, key: 'controllers[0].params', word: no_such_setting}
mpc_nonlinear_bad_option.yaml: {category: controller, key: 'controllers[0].params', word: no_such_option}
gain_wrong_length.yaml: {category: controller, key: 'controllers[0].params', word: "'kp' has 3 values for a rig with 1 DOF"}
merge_key_not_mapping.yaml: {category: syntax, key: '', word: merge key}
unhashable_key.yaml: {category: syntax, key: scenario, word: plain name or number}
binary_tag.yaml: {category: syntax, key: '', word: base64}
set_bad_yaml: {category: syntax, file: set_targets.yaml, args: [--set, 'scenario.duration=[1, 2'], names: --set, key: scenario.duration, word: cannot read the value}
set_unknown_key_preset_rig: {category: unknown key, file: set_targets.yaml, args: [--set, scenario.rig.mas=0.6], names: --set, key: scenario.rig.mas, word: unknown}
out_empty: {category: command line, file: set_targets.yaml, args: [--out, ''], key: null, names: '', word: --out is empty}
bool_seeds.yaml: {category: boolean as number, key: 'sweep.seeds[1]', word: boolean}
bool_band.yaml: {category: boolean as number, key: metrics.band, word: boolean}
pid_gain_wrong_length.yaml: {category: controller, key: 'controllers[0].params', word: "'ki' has 2 values"}
claim_unknown_key.yaml: {category: claims, key: 'claims[0].margn', word: margin}
claim_margin_negative.yaml: {category: claims, key: 'claims[0].margin', word: '>= 0'}
claim_unknown_metric.yaml: {category: claims, key: 'claims[0].metric', word: max_err_z}
claim_margin_and_tolerance.yaml: {category: claims, key: 'claims[0]', word: not both}
# text: every key and string printable (study/core/text.py), checked once at load
text_nul_label.yaml: {category: text, key: 'controllers[0].label', word: U+0000 (NUL)}
text_esc_description.yaml: {category: text, key: description, word: U+001B (ESC)}
text_line_separator_claim.yaml: {category: text, key: 'claims[0].text', word: U+2028 (line separator)}
text_bidi_case_label.yaml: {category: text, key: 'sweep.cases[0].label', word: U+202E}
text_del_claim_name.yaml: {category: text, key: 'claims[0].name', word: U+007F (DEL)}
text_tab_in_label.yaml: {category: text, key: 'controllers[0].label', word: U+0009 (tab)}
text_label_underscore.yaml: {category: text, key: 'controllers[0].label', word: "legends hide"}
text_c1_dof_name.yaml: {category: text, key: 'scenario.rig.dof_names[0]', word: U+0085}
text_in_a_key.yaml: {category: text, key: 'controllers[0].params.k\x1b[0mp', word: the key holds}
# cross-references: every name a claim or a rig gives resolved at load
dof_names_repeated.yaml: {category: cross-reference, key: scenario.rig.dof_names, word: distinct}
claim_subject_unknown.yaml: {category: cross-reference, key: 'claims[0].subject', word: "did you mean 'ENV'?"}
claim_against_glob_nothing.yaml: {category: cross-reference, key: 'claims[0].against[0]', word: matches no controller}
claim_against_itself.yaml: {category: cross-reference, key: 'claims[0].against[0]', word: compared with itself}
claim_metric_text_column.yaml: {category: cross-reference, key: 'claims[0].metric', word: text column}
claim_metric_label.yaml: {category: cross-reference, key: 'claims[0].metric', word: text column}
claim_case_unknown.yaml: {category: cross-reference, key: 'claims[0].cases[0]', word: "did you mean 'light'?"}
claim_trend_repeated_case.yaml: {category: cross-reference, key: 'claims[0].over[2]', word: listed twice}
claim_subject_not_in_its_cases.yaml: {category: cross-reference, key: 'claims[0].subject', word: runs in none of the claim's cases}
claim_against_never_beside_subject.yaml: {category: cross-reference, key: 'claims[0].against[0]', word: nothing to compare}
claim_trend_over_a_case_not_run.yaml: {category: cross-reference, key: 'claims[0].over[0]', word: does not run in case 'light'}
# ---- reliability review, classes 4, 5, 7, 8 (docs/reliability.md: budgets, rig geometry,
# the time grid, physical-sanity bounds). Budgets count every sub-step and the bytes a run
# allocates (study/schemas/budget.py).
budget_drive_substep.yaml: {category: budget, key: scenario.effects.drive.substep, word: sub-steps}
budget_drive_default_substep.yaml: {category: budget, key: scenario.effects.drive, word: sub-steps}
budget_sample_time_tiny.yaml: {category: budget, key: 'scenario.effects.disturbances[0].sample_time', word: sub-steps}
budget_twenty_hours.yaml: {category: budget, key: scenario, word: plant steps}
budget_memory.yaml: {category: budget, key: scenario, word: GiB}
# Rig geometry, named at the rig's key (plants/rig.py, plants/rigid.py).
anchors_coincident_third.yaml: {category: geometry, key: 'scenario.rig.anchors[2]', word: 'coincides with rig.anchors[0]'}
anchors_collinear.yaml: {category: geometry, key: scenario.rig.anchors, word: rank 1}
anchors_collinear_on_path.yaml: {category: geometry, key: scenario.rig.anchors, word: of the reference}
rigid_radial_attachments.yaml: {category: geometry, key: scenario.rig.attachments, word: rank 3}
inertia_negative.yaml: {category: geometry, key: scenario.rig.inertia, word: positive definite}
inertia_ill_conditioned.yaml: {category: geometry, key: scenario.rig.inertia, word: condition number}
# The time grid: exact or refused (study/loop/timing.py).
duration_not_whole_steps.yaml: {category: timing, key: scenario, word: nearest valid durations}
period_one_and_a_half_dt.yaml: {category: timing, key: scenario, word: whole multiple}
sample_time_not_multiple_of_dt.yaml: {category: timing, key: 'scenario.effects.disturbances[1].sample_time', word: whole multiple}
# Physical-sanity bounds on the numbers of the inputs (study/schemas/scenario.py).
mass_huge.yaml: {category: range, key: scenario.rig.mass, word: sanity bound}
gain_huge.yaml: {category: range, key: 'controllers[0].params.kp', word: sanity bound}
