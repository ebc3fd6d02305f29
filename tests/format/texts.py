"""Small ASF/AMC texts and number spellings shared by the format tests."""

MINI_ASF = """\
# test skeleton
:version 1.10
:name mini
:units
  mass 1.0
  length 0.45
  angle deg
:documentation
   two lines
   of text
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name hip
     direction 0 1 0
     length 2
     axis 0 0 0  XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 2
     name knee
     direction 0 -1 0
     length 3
     axis 0 0 20 XYZ
    dof rx
    limits (-10.0 170.0)
  end
  begin
     id 3
     name toe
     direction 0 0 1
     length 1
     axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root hip
    hip knee
    knee toe
  end
"""

MINI_AMC = """\
#!OML:ASF mini.asf
:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 4 5 6
hip 10 20 30
knee 45
2
root 1.5 2.5 3.5 4.5 5.5 6.5
hip 11 21 31
knee 46
3
root 2 3 4 5 6 7
hip 12 22 32
knee 47
"""

#: Spellings of a number the AMC grammar accepts (read as ``float()`` reads them) and refuses.
NUMBER_SPELLINGS = [
    *(
        "0",
        "-0",
        "+0",
        "7",
        "-7",
        ".5",
        "-.5",
        "+.5",
        "5.",
        "-5.",
        "0.000",
        "00012.5000",
        "12345678.12345678",
    ),
    *("-12345678.12345678", "123456789.5", "1.123456789", "99999999.99999999", "9007199254740993"),
    *("9007199254740992", "1e5", "1E-05", "-4.15846e-05", "1e+022", "1e22", "1e-22", "1e23", "1e-23"),
    *("2.5e-3", "1e0", "1e000", "1e0001", "7.62852e-016", "-0.0e-0", "1234567890123456", "0.1", "0.3"),
    *("-17.8071", "89.6453", "1.91563e-15", "2.2250738585072014e-308", "1e-320", "123456.7e-10"),
]
BAD_SPELLINGS = [
    "e5",
    "-",
    "+",
    ".",
    "-.",
    "1e",
    "1e+",
    "1-2",
    "1.2.3",
    "--1",
    "1e5.0",
    "nan",
    "inf",
    "1e999",
]
BAD_SPELLINGS += ["0x10", "1,5", "1.5e-", "12345678901234567890e", ".e1", "1ee5", "1e5e5"]
