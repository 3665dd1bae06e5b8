"""Configuration YAML within limits: bombs, recursion, size, long integers, syntax errors."""
import resource

import pytest
import yaml

from trt_common import safe_yaml


def laughs(levels=9, width=9):
    """A "billion laughs" document: ``width ** levels`` strings from a few hundred bytes."""
    lines = ['a: &a [' + ','.join(['"lol"'] * width) + ']']
    for i in range(1, levels):
        prev, cur = chr(ord('a') + i - 1), chr(ord('a') + i)
        lines.append(f'{cur}: &{cur} [' + ','.join([f'*{prev}'] * width) + ']')
    return '\n'.join(lines) + '\n'


def test_an_alias_bomb_is_refused_before_it_is_expanded(tmp_path):
    path = tmp_path / 'bomb.yaml'
    path.write_text(laughs())
    assert path.stat().st_size < 600
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(ValueError) as info:
        safe_yaml.load_file(path, 'scenario')
    message = str(info.value)
    assert message.startswith(f'scenario {path}: line ')
    assert 'more than 100000 nodes with its aliases expanded' in message
    assert '\n' not in message and len(message) < 200
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 50_000   # [kB]


def test_many_aliases_are_refused_even_if_small():
    text = 'a: &a 1\nb: [' + ', '.join(['*a'] * 101) + ']\n'
    with pytest.raises(ValueError, match=r'<t>:2:.*more than 100 aliases'):
        safe_yaml.load_text(text, '<t>')
    assert safe_yaml.load_text('a: &a 1\nb: [' + ', '.join(['*a'] * 100) + ']\n')['b'] == \
        [1] * 100


def test_a_recursive_alias_is_refused():
    with pytest.raises(ValueError, match='an alias that contains itself'):
        safe_yaml.load_text('segments: &s [1, *s]\n')


def test_deep_nesting_is_an_error_not_a_crash():
    with pytest.raises(ValueError, match='nested too deeply'):
        safe_yaml.load_text('x: ' + '[' * 20000 + ']' * 20000 + '\n')


def test_shared_nodes_count_once_per_use():
    node = yaml.compose('a: &a [1, 2]\nb: [*a, *a]\n', Loader=safe_yaml.LimitedLoader)
    # mapping, 2 keys, a's list (3 nodes), b's list holding a twice: 1 + 2 + 3 + 1 + 2 * 3
    assert safe_yaml.expanded_size(node) == 13
    with pytest.raises(ValueError, match='more than 12 nodes'):
        safe_yaml.expanded_size(node, limit=12)


def test_an_integer_too_long_to_convert_names_line_and_column():
    with pytest.raises(ValueError) as info:
        safe_yaml.load_text('x: 1\ny: ' + '9' * 5000 + '\n', 'f.yaml')
    message = str(info.value)
    assert message.startswith('f.yaml:2:4: integer ') and 'limit (4300 digits)' in message
    assert len(message) < 200


def test_a_large_file_is_not_read(tmp_path):
    path = tmp_path / 'big.yaml'
    path.write_text('segments:\n' + '  - {a: 1}\n' * 100_000)
    with pytest.raises(ValueError, match=r'larger than 1,000,000 bytes; not read'):
        safe_yaml.load_file(path, 'scenario')
    path.write_text('segments:\n' + '  - {a: 1}\n' * 100)
    with pytest.raises(ValueError, match=r'larger than 1,000 bytes'):
        safe_yaml.load_file(path, 'scenario', max_bytes=1000)
    assert safe_yaml.load_file(path, 'scenario', max_bytes=1111)['segments'][99] == {'a': 1}


@pytest.mark.parametrize('text, where', [
    ('mass: 1.2\ninertia: [[1, 0],\n  x: : 3\n', ':3:6: not valid YAML: expected the node'),
    ('a: 1\n\tb: 2\n', ':2:1: not valid YAML: found character'),
    ('a: 1\na: {b\n', ':3:1: not valid YAML: '),
])
def test_a_syntax_error_is_one_line_with_file_line_and_column(tmp_path, text, where):
    path = tmp_path / 'vehicle.yaml'
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        safe_yaml.load_file(path, 'vehicle file')
    message = str(info.value)
    assert message.startswith(f'vehicle file {path}{where}'), message
    assert '\n' not in message


def test_unreadable_and_binary_files_are_one_line_errors(tmp_path):
    with pytest.raises(ValueError, match='cannot read it: No such file or directory'):
        safe_yaml.load_file(tmp_path / 'nope.yaml', 'scenario')
    with pytest.raises(ValueError, match='cannot read it: Is a directory'):
        safe_yaml.load_file(tmp_path, 'scenario')
    (tmp_path / 'bin.yaml').write_bytes(b'a: \xff\xfe\n')
    with pytest.raises(ValueError, match=r'not UTF-8 text \(byte 3\)'):
        safe_yaml.load_file(tmp_path / 'bin.yaml', 'scenario')


def test_short_never_expands_a_shared_or_huge_value():
    shared = ['lol'] * 9
    for _ in range(8):
        shared = [shared] * 9                 # 9 ** 9 leaves if printed in full
    assert len(safe_yaml.short(shared)) <= safe_yaml.MAX_QUOTE
    loop = []
    loop.append(loop)
    assert len(safe_yaml.short(loop)) <= safe_yaml.MAX_QUOTE
    text = safe_yaml.short('x' * 10**6)
    assert '...' in text and len(text) <= safe_yaml.MAX_QUOTE
    assert safe_yaml.short(10**400) == '<an integer of about 401 digits>'
    assert safe_yaml.short(-(10**5000)).startswith('-<an integer of about 5001 digits')
    assert safe_yaml.short(1.5) == '1.5' and safe_yaml.short('roll') == "'roll'"
