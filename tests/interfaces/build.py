#!/usr/bin/env python3
"""Generate and install rclpy type support for the vendored interfaces in tests/interfaces.

Run with the interpreter of the venv to install into (tests/setup_venv.sh does):

    tests/.venv/bin/python tests/interfaces/build.py

The ROS 2 Jazzy wheels from PyPI ship the rosidl generators but no CMake toolchain that
could run `rosidl_generate_interfaces` (their exported CMake targets point at the wheel
builder's /opt/python), so this script does by hand what that CMake function does for
the C and Python generators, in the same order and with the same generator arguments:

  rosidl_adapter (.action -> .idl) -> rosidl_generator_type_description (.json, type
  hashes) -> rosidl_generator_c, rosidl_typesupport_introspection_c,
  rosidl_typesupport_fastrtps_c, rosidl_typesupport_c, rosidl_generator_py

then compiles the generated C/C++ with the system gcc/g++ against the headers and
libraries of the venv, and installs it in the layout of the ros-* wheels:

  <venv>/lib/lib<pkg>__<generator>.so                    (on the bootstrapper's
                                                          LD_LIBRARY_PATH)
  <site-packages>/<pkg>/                                 (Python package and the
      <pkg>_s__rosidl_typesupport_{c,fastrtps_c,          extension modules that
      introspection_c}.cpython-311-*.so                   rosidl_generator_py imports)
  <venv>/include/<pkg>/<pkg>/...                         (C headers)
  <venv>/share/<pkg>/action/*.{action,idl,json}          (interface definitions)
  <venv>/share/ament_index/resource_index/{packages,rosidl_interfaces}/<pkg>

Only the C++ typesupports (rclcpp) are left out: nothing here uses them.
Any failure raises and exits non-zero; the work directory is kept for inspection.
"""
import json
import os
import pathlib
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile

HERE = pathlib.Path(__file__).resolve().parent

# package -> (interface files relative to tests/interfaces/<package>, dependency packages).
# The dependencies are every package whose types the generated code references, directly
# or through an action's implicit types (goal ids, service events, cancel/status).
PACKAGES = {
    'nav2_msgs': (
        ['action/NavigateToPose.action'],
        ['builtin_interfaces', 'std_msgs', 'geometry_msgs', 'unique_identifier_msgs',
         'service_msgs', 'action_msgs'],
    ),
}

# As rosidl_generator_py_get_typesupports orders them (ament index, then the dispatcher).
PY_TYPESUPPORTS = ['rosidl_typesupport_fastrtps_c', 'rosidl_typesupport_introspection_c',
                   'rosidl_typesupport_c']
C_TYPESUPPORTS = ['rosidl_typesupport_fastrtps_c', 'rosidl_typesupport_introspection_c']

PREFIX = pathlib.Path(sys.prefix)
SHARE = PREFIX / 'share'
INCLUDE = PREFIX / 'include'
LIB = PREFIX / 'lib'
SITE = pathlib.Path(sysconfig.get_paths()['purelib'])
EXT_SUFFIX = sysconfig.get_config_var('EXT_SUFFIX')


def log(msg):
    print(f'build.py: {msg}', flush=True)


def run(cmd):
    try:
        subprocess.run(cmd, check=True)
    except subprocess.CalledProcessError:
        raise SystemExit(f'build.py: command failed:\n  {shlex.join(map(str, cmd))}')


def camel_to_snake(name):
    # rosidl_pycommon.convert_camel_case_to_lower_case_underscore, as the generators name
    # their output files
    from rosidl_pycommon import convert_camel_case_to_lower_case_underscore
    return convert_camel_case_to_lower_case_underscore(name)


def write_args(path, **kwargs):
    path.write_text(json.dumps(kwargs, indent=2))
    return str(path)


def configure_visibility(template, out, pkg):
    # CMake's configure_file(@ONLY) of the generators' visibility_control.h.in
    text = template.read_text()
    text = text.replace('@PROJECT_NAME@', pkg).replace('@PROJECT_NAME_UPPER@', pkg.upper())
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)


def generate(pkg, work):
    from rosidl_adapter.action import convert_action_to_idl
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_adapter.srv import convert_srv_to_idl
    from rosidl_generator_c import generate_c
    from rosidl_generator_py import generate_py
    from rosidl_generator_type_description import generate_type_hash
    from rosidl_typesupport_c import generate_c as generate_typesupport_c
    from rosidl_typesupport_fastrtps_c import generate_typesupport_fastrtps_c
    from rosidl_typesupport_introspection_c import generate_c as generate_introspection_c

    files, deps = PACKAGES[pkg]
    src = HERE / pkg
    for dep in deps:
        if not (SHARE / dep).is_dir():
            raise SystemExit(f'build.py: dependency {dep} of {pkg} is not installed in '
                             f'{PREFIX} (missing from tests/requirements.txt?)')

    # 1. rosidl_adapter: .msg/.srv/.action -> .idl
    adapter_out = work / 'rosidl_adapter' / pkg
    idl_rel = []
    for rel in files:
        ext = pathlib.Path(rel).suffix
        convert = {'.msg': convert_msg_to_idl, '.srv': convert_srv_to_idl,
                   '.action': convert_action_to_idl}[ext]
        out_dir = adapter_out / pathlib.Path(rel).parent
        idl = convert(src, pkg, pathlib.Path(rel), out_dir)
        idl_rel.append(pathlib.Path(idl).relative_to(adapter_out).as_posix())
    idl_tuples = [f'{adapter_out}:{rel}' for rel in idl_rel]
    ros_interface_dependencies = [
        f'{dep}:{idl}' for dep in deps
        for sub in ('msg', 'srv', 'action')
        for idl in sorted((SHARE / dep / sub).glob('*.idl'))
    ]

    def common(gen, **extra):
        return dict(
            package_name=pkg,
            output_dir=str(work / gen / pkg),
            template_dir=str(SHARE / gen / 'resource'),
            idl_tuples=idl_tuples,
            ros_interface_dependencies=ros_interface_dependencies,
            target_dependencies=[],
            **extra)

    # 2. type descriptions and hashes (.json), needed by the C generator
    td_out = work / 'rosidl_generator_type_description' / pkg
    generate_type_hash(write_args(
        work / 'type_description_args.json',
        package_name=pkg, output_dir=str(td_out), idl_tuples=idl_tuples,
        include_paths=[f'{dep}:{SHARE / dep}' for dep in deps]))
    type_description_tuples = [
        f'{rel}:{td_out / pathlib.Path(rel).with_suffix(".json")}' for rel in idl_rel]

    # 3. C structs and functions
    generate_c(write_args(
        work / 'generator_c_args.json',
        **common('rosidl_generator_c',
                 type_description_tuples=type_description_tuples,
                 ros_interface_files=[str(src / rel) for rel in files])))
    # 4. C typesupports and the dispatcher
    generate_introspection_c(write_args(
        work / 'introspection_c_args.json', **common('rosidl_typesupport_introspection_c')))
    generate_typesupport_fastrtps_c(write_args(
        work / 'fastrtps_c_args.json', **common('rosidl_typesupport_fastrtps_c')))
    generate_typesupport_c(write_args(
        work / 'typesupport_c_args.json', **common('rosidl_typesupport_c')), C_TYPESUPPORTS)
    for gen in ('rosidl_generator_c', 'rosidl_typesupport_introspection_c',
                'rosidl_typesupport_fastrtps_c'):
        configure_visibility(SHARE / gen / 'resource' / f'{gen}__visibility_control.h.in',
                             work / gen / pkg / 'msg' / f'{gen}__visibility_control.h', pkg)
    # 5. Python classes and their C conversion functions and extension modules
    py_out = work / 'rosidl_generator_py' / pkg
    py_out.mkdir(parents=True, exist_ok=True)
    (py_out / '__init__.py').write_text('')
    generate_py(write_args(work / 'generator_py_args.json', **common('rosidl_generator_py')),
                PY_TYPESUPPORTS)
    return idl_rel, deps


def compile_all(pkg, deps, work):
    import numpy

    stage_lib = work / 'stage' / 'lib'
    stage_py = work / 'stage' / 'python' / pkg
    stage_lib.mkdir(parents=True)
    shutil.copytree(work / 'rosidl_generator_py' / pkg, stage_py,
                    ignore=shutil.ignore_patterns('*.c'))

    cc = os.environ.get('CC', 'gcc')
    cxx = os.environ.get('CXX', 'g++')
    for compiler in (cc, cxx):
        if not shutil.which(compiler):
            raise SystemExit(f'build.py: no {compiler} on PATH: the generated type support is '
                             'C and C++ (install gcc and g++, or set CC / CXX)')
    # every runtime package of the wheels installs its headers in include/<package>/, except
    # the vendored libraries (fastcdr, fastrtps), whose headers sit in include/ itself
    includes = [f'-I{d}' for d in sorted(INCLUDE.iterdir()) if d.is_dir()] + [f'-I{INCLUDE}']
    common = ['-O2', '-fPIC', '-shared', '-Wall', '-Wextra', '-Wno-unused-parameter']
    link_common = [f'-L{stage_lib}', f'-L{LIB}', '-Wl,--as-needed']

    def gen_dir(gen):
        return f'-I{work / gen}'

    def sources(gen, pattern):
        found = sorted((work / gen / pkg).rglob(pattern))
        if not found:
            raise SystemExit(f'build.py: {gen} generated no {pattern} files')
        return [str(p) for p in found]

    def dep_libs(suffix):
        return [f'-l{dep}__{suffix}' for dep in deps]

    def shared_lib(name, compiler, std, srcs, define, incs, libs):
        out = stage_lib / f'lib{pkg}__{name}.so'
        log(f'compiling {out.name}')
        defines = [f'-D{define}'] if define else []
        run([compiler, std, *common, *defines, *incs, *includes, *srcs, '-o', out,
             *link_common, "-Wl,-rpath,$ORIGIN", *libs])

    shared_lib('rosidl_generator_c', cc, '-std=c11',
               sources('rosidl_generator_c', '*.c'),
               f'ROSIDL_GENERATOR_C_BUILDING_DLL_{pkg}',
               [gen_dir('rosidl_generator_c')],
               [*dep_libs('rosidl_generator_c'), '-lrosidl_runtime_c', '-lrcutils'])
    shared_lib('rosidl_typesupport_introspection_c', cc, '-std=c11',
               sources('rosidl_typesupport_introspection_c', '*.c'),
               f'ROSIDL_TYPESUPPORT_INTROSPECTION_C_BUILDING_DLL_{pkg}',
               [gen_dir('rosidl_typesupport_introspection_c'), gen_dir('rosidl_generator_c')],
               [f'-l{pkg}__rosidl_generator_c', *dep_libs('rosidl_typesupport_introspection_c'),
                '-lrosidl_typesupport_introspection_c', '-lrosidl_runtime_c'])
    shared_lib('rosidl_typesupport_fastrtps_c', cxx, '-std=c++17',
               sources('rosidl_typesupport_fastrtps_c', '*.cpp'),
               f'ROSIDL_TYPESUPPORT_FASTRTPS_C_BUILDING_DLL_{pkg}',
               [gen_dir('rosidl_typesupport_fastrtps_c'), gen_dir('rosidl_generator_c')],
               [f'-l{pkg}__rosidl_generator_c', *dep_libs('rosidl_typesupport_fastrtps_c'),
                *dep_libs('rosidl_generator_c'), '-lrosidl_typesupport_fastrtps_c',
                '-lrosidl_typesupport_fastrtps_cpp', '-lrosidl_runtime_c', '-lrmw',
                '-lfastcdr', '-lrcutils'])
    shared_lib('rosidl_typesupport_c', cxx, '-std=c++17',
               sources('rosidl_typesupport_c', '*.cpp'),
               f'ROSIDL_GENERATOR_C_BUILDING_DLL_{pkg}',
               [gen_dir('rosidl_generator_c')],
               [f'-l{pkg}__rosidl_generator_c', *dep_libs('rosidl_typesupport_c'),
                '-lrosidl_typesupport_c', '-lrosidl_runtime_c', '-lrcutils'])
    py_incs = [f'-I{sysconfig.get_paths()["include"]}', f'-I{numpy.get_include()}',
               gen_dir('rosidl_generator_c'), gen_dir('rosidl_generator_py')]
    py_srcs = [s for s in sources('rosidl_generator_py', '*_s.c') if '.ep.' not in s]
    shared_lib('rosidl_generator_py', cc, '-std=c11', py_srcs, None,
               py_incs,
               [f'-l{pkg}__rosidl_generator_c', f'-l{pkg}__rosidl_typesupport_c',
                *dep_libs('rosidl_generator_py'), *dep_libs('rosidl_generator_c'),
                '-lrosidl_runtime_c', '-lrcutils'])
    for ts in PY_TYPESUPPORTS:
        src = work / 'rosidl_generator_py' / pkg / f'_{pkg}_s.ep.{ts}.c'
        out = stage_py / f'{pkg}_s__{ts}{EXT_SUFFIX}'
        log(f'compiling {out.name}')
        # the extension sits in <venv>/lib/python3.X/site-packages/<pkg>/
        run([cc, '-std=c11', *common, *py_incs, *includes, str(src), '-o', out,
             *link_common, '-Wl,-rpath,$ORIGIN/../../..', f'-l{pkg}__rosidl_generator_py',
             f'-l{pkg}__{ts}', f'-l{pkg}__rosidl_typesupport_c', '-lrosidl_runtime_c',
             '-lrosidl_typesupport_c', '-lrmw', '-lrcutils'])
    return stage_lib, stage_py


def install(pkg, files, idl_rel, work, stage_lib, stage_py):
    src = HERE / pkg
    for so in stage_lib.iterdir():
        # replace, never overwrite in place: a running interpreter may have it mapped
        tmp = LIB / f'.{so.name}.tmp'
        shutil.copy2(so, tmp)
        os.replace(tmp, LIB / so.name)
    dest_py = SITE / pkg
    if dest_py.exists():
        shutil.rmtree(dest_py)
    shutil.copytree(stage_py, dest_py)
    dest_inc = INCLUDE / pkg / pkg
    if dest_inc.exists():
        shutil.rmtree(dest_inc)
    for gen in ('rosidl_generator_c', 'rosidl_typesupport_introspection_c',
                'rosidl_typesupport_fastrtps_c'):
        shutil.copytree(work / gen / pkg, dest_inc, dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns('*.cpp'))
    dest_share = SHARE / pkg
    if dest_share.exists():
        shutil.rmtree(dest_share)
    for rel, idl in zip(files, idl_rel):
        d = dest_share / pathlib.Path(rel).parent
        d.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src / rel, d)
        shutil.copy2(work / 'rosidl_adapter' / pkg / idl, d)
        shutil.copy2(work / 'rosidl_generator_type_description' / pkg /
                     pathlib.Path(idl).with_suffix('.json'), d)
    index = SHARE / 'ament_index' / 'resource_index'
    (index / 'packages').mkdir(parents=True, exist_ok=True)
    (index / 'packages' / pkg).write_text('')
    (index / 'rosidl_interfaces').mkdir(parents=True, exist_ok=True)
    (index / 'rosidl_interfaces' / pkg).write_text(
        '\n'.join(sorted([*files, *idl_rel])) + '\n')


def main():
    for pkg, (files, _) in PACKAGES.items():
        work = pathlib.Path(tempfile.mkdtemp(prefix=f'hgq-{pkg}-'))
        log(f'generating {pkg} ({", ".join(files)}) in {work}')
        idl_rel, deps = generate(pkg, work)
        stage_lib, stage_py = compile_all(pkg, deps, work)
        install(pkg, files, idl_rel, work, stage_lib, stage_py)
        shutil.rmtree(work)
        log(f'installed {pkg} into {PREFIX}')


if __name__ == '__main__':
    main()
