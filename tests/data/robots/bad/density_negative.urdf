<?xml version="1.0"?>
<!-- negative density (the line marked ERR is where the error must point) -->
<robot name="bad">
<link name="a"><inertial><mass value="1"/></inertial>
<fluid>
<density>-1</density> <!-- ERR -->
</fluid></link>
</robot>
