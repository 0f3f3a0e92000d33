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
anchors_coincident.yaml: {category: geometry, key: scenario.rig, word: coincide}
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
